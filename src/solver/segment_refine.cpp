#include "openmocap/solver/segment_refine.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/solver/model_config.hpp"

namespace omc {

namespace {
// Points closer than this to the joint fix no orientation (the CMU root's
// children start at the root).
constexpr double kMinOffset = 1e-4;

int joint_index(const SolverConfig& c, const std::string& name, const char* what) {
  auto it = std::find(c.joint_names.begin(), c.joint_names.end(), name);
  if (it == c.joint_names.end())
    throw Error(std::string("segment refinement: ") + what + " '" + name + "' is not a joint of the model's skeleton");
  return static_cast<int>(it - c.joint_names.begin());
}
}  // namespace

Json SegmentRefineConfig::to_json() const {
  Json w = Json::object();
  for (const auto& [name, weight] : prior_weights) w[name] = weight;
  return Json{{"prior_weights", w}, {"fixed_joints", fixed_joints}};
}

SegmentRefineConfig SegmentRefineConfig::from_json(const Json& j, const std::string& file) {
  SegmentRefineConfig c;
  if (!j.is_object()) throw_json_error(file, "'segment_refine' is not an object");
  const Json w = j.value("prior_weights", Json::object());
  if (!w.is_object()) throw_json_error(file, "'segment_refine.prior_weights' is not an object");
  for (auto it = w.begin(); it != w.end(); ++it) {
    if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() < 0)
      throw_json_error(file, "'segment_refine.prior_weights." + it.key() + "' is not a finite weight >= 0");
    c.prior_weights[it.key()] = it->get<double>();
  }
  const Json f = j.value("fixed_joints", Json::array());
  if (!f.is_array()) throw_json_error(file, "'segment_refine.fixed_joints' is not an array");
  for (const auto& n : f) {
    if (!n.is_string()) throw_json_error(file, "'segment_refine.fixed_joints' holds a non-string");
    c.fixed_joints.push_back(n.get<std::string>());
  }
  return c;
}

SegmentRefiner::SegmentRefiner(const SolverConfig& c, std::span<const Vec3> rest_joints,
                               const SegmentRefineConfig& refine) {
  const int J = c.num_joints(), K = c.num_markers();
  if (static_cast<int>(rest_joints.size()) != J)
    throw Error("segment refinement: " + std::to_string(rest_joints.size()) + " rest joints for a skeleton of " +
                std::to_string(J) + " joints");
  std::vector<bool> fixed(static_cast<size_t>(J), false);
  for (const auto& n : refine.fixed_joints) {
    const int j = joint_index(c, n, "fixed joint");
    if (c.parents[j] < 0) throw Error("segment refinement: the root joint '" + n + "' cannot be fixed");
    fixed[j] = true;
  }
  // owner[j]: the joint whose rotation moves j's points (j, or the first
  // ancestor that is not fixed). Parents come before their children.
  std::vector<int> owner(static_cast<size_t>(J));
  for (int j = 0; j < J; ++j) owner[j] = fixed[j] ? owner[c.parents[j]] : j;
  segments_.assign(static_cast<size_t>(J), Segment{});
  for (int j = 0; j < J; ++j) {
    if (c.parents[j] < 0) continue;
    const int o = owner[c.parents[j]];
    const Vec3 t = rest_joints[j] - rest_joints[o];
    if (fixed[j]) segments_[o].followers.push_back(j);
    if (t.norm() < kMinOffset) continue;
    segments_[o].joint_points.push_back(j);
    segments_[o].joint_rest.push_back(t);
    segments_[o].inertia += t.squaredNorm();
  }
  if (static_cast<int>(c.marker_anchors.size()) == K)
    for (int k = 0; k < K; ++k) {
      const int o = owner[c.marker_anchors[k]];
      const Vec3 t = c.rest_markers[k] - rest_joints[o];
      if (t.norm() < kMinOffset) continue;
      segments_[o].marker_points.push_back(k);
      segments_[o].marker_rest.push_back(t);
      segments_[o].inertia += t.squaredNorm();
    }
  for (const auto& [name, weight] : refine.prior_weights) {
    const int j = joint_index(c, name, "refined joint");
    if (fixed[j]) throw Error("segment refinement: joint '" + name + "' is both refined and fixed");
    if (!has_segment(j))
      throw Error("segment refinement: joint '" + name + "' has no child joint or marker off the joint to fit");
    active_.emplace_back(j, weight);
  }
}

Quat SegmentRefiner::refine_joint(int j, double prior_weight, std::span<const Vec3> joints,
                                  std::span<const Vec3> markers, const Quat& network) const {
  const Segment& s = segments_.at(static_cast<size_t>(j));
  const Vec3& p = joints[j];
  // Maximise sum_i y_i . R t_i + lambda tr(R_net^T R) = tr(R M).
  Mat3 M = (prior_weight * s.inertia) * network.toRotationMatrix().transpose();
  for (size_t i = 0; i < s.joint_points.size(); ++i)
    M.noalias() += s.joint_rest[i] * (joints[s.joint_points[i]] - p).transpose();
  for (size_t i = 0; i < s.marker_points.size(); ++i)
    M.noalias() += s.marker_rest[i] * (markers[s.marker_points[i]] - p).transpose();
  if (!M.allFinite()) return network;
  const Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1.0;
  return Quat(svd.matrixV() * D * svd.matrixU().transpose()).normalized();
}

void SegmentRefiner::refine(std::span<const Vec3> joints, std::span<const Vec3> markers,
                            std::span<Quat> world) const {
  for (const auto& [j, weight] : active_) {
    world[j] = refine_joint(j, weight, joints, markers, world[j]);
    for (int f : segments_[j].followers) world[f] = world[j];
  }
}

}  // namespace omc
