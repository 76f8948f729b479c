#include "openmocap/baselines/subject.hpp"

#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/solver/model_config.hpp"

namespace omc {

void SubjectModel::validate() const {
  const int K = markers(), J = joints();
  if (J == 0) throw Error("subject: the skeleton has no joints");
  if (static_cast<int>(marker_bone.size()) != K || static_cast<int>(marker_offsets.size()) != K)
    throw Error("subject: " + std::to_string(K) + " marker names but " + std::to_string(marker_bone.size()) +
                " bones and " + std::to_string(marker_offsets.size()) + " offsets");
  if (!bone_candidates.empty() && static_cast<int>(bone_candidates.size()) != K)
    throw Error("subject: bone_candidates has " + std::to_string(bone_candidates.size()) + " entries, markers " +
                std::to_string(K));
  for (int k = 0; k < K; ++k) {
    if (marker_bone[k] < 0 || marker_bone[k] >= J)
      throw Error("subject: marker " + marker_names[k] + " rides on joint " + std::to_string(marker_bone[k]) +
                  ", skeleton has " + std::to_string(J));
    if (!marker_offsets[k].allFinite()) throw Error("subject: marker " + marker_names[k] + " has a non-finite offset");
  }
  for (int j = 0; j < J; ++j)
    if (!skeleton.offset(j).allFinite()) throw Error("subject: joint " + skeleton.name(j) + " has a non-finite offset");
}

void SubjectModel::markers_of_pose(const Pose& pose, std::vector<Vec3>& out) const {
  const int K = markers();
  out.resize(K);
  for (int k = 0; k < K; ++k) {
    const int b = marker_bone[k];
    out[k] = pose.positions[b] + pose.rotations[b] * marker_offsets[k];
  }
}

std::vector<Vec3> SubjectModel::rest_markers() const {
  const auto rj = skeleton.rest_positions();
  std::vector<Vec3> r(markers());
  for (int k = 0; k < markers(); ++k) r[k] = rj[marker_bone[k]] + marker_offsets[k];
  return r;
}

std::vector<double> SubjectModel::bone_lengths() const {
  std::vector<double> r(joints(), 0.0);
  for (int j = 1; j < joints(); ++j) r[j] = skeleton.offset(j).norm();
  return r;
}

std::vector<std::vector<int>> layout_bone_candidates(const MarkerLayout& layout, const Skeleton& skeleton,
                                                     const std::vector<std::string>& marker_names) {
  std::vector<std::vector<int>> r;
  for (const auto& name : marker_names) {
    const auto i = layout.find(name);
    if (!i) throw Error("subject: marker " + name + " is not in layout " + layout.name());
    const MarkerSpec& spec = layout.marker(*i);
    std::vector<int> c;
    for (const auto& seg : spec.segments)
      if (auto j = skeleton.find(seg)) c.push_back(*j);
    if (c.empty()) {
      if (auto j = skeleton.find(spec.landmark.at)) c.push_back(*j);
    }
    if (c.empty())
      throw Error("subject: no segment of marker " + name + " (layout " + layout.name() + ") is a skeleton joint");
    r.push_back(std::move(c));
  }
  return r;
}

SubjectModel subject_from_rest(const std::vector<std::string>& joint_names, const std::vector<int>& parents,
                               const std::vector<Vec3>& rest_joints, const std::vector<std::string>& marker_names,
                               const std::vector<Vec3>& rest_markers, const MarkerLayout& layout) {
  const size_t J = joint_names.size();
  if (parents.size() != J || rest_joints.size() != J)
    throw Error("subject: " + std::to_string(J) + " joint names, " + std::to_string(parents.size()) + " parents, " +
                std::to_string(rest_joints.size()) + " rest joints");
  if (rest_markers.size() != marker_names.size())
    throw Error("subject: " + std::to_string(marker_names.size()) + " marker names, " +
                std::to_string(rest_markers.size()) + " rest markers");
  SubjectModel s;
  for (size_t j = 0; j < J; ++j) {
    const int p = parents[j];
    if (p >= static_cast<int>(j) || (j > 0 && p < 0) || (j == 0 && p != -1))
      throw Error("subject: joint " + joint_names[j] + " has parent " + std::to_string(p) +
                  " (the root must come first and parents before children)");
    s.skeleton.add_joint(joint_names[j], p, p < 0 ? Vec3::Zero() : Vec3(rest_joints[j] - rest_joints[p]));
  }
  s.marker_names = marker_names;
  s.bone_candidates = layout_bone_candidates(layout, s.skeleton, marker_names);
  const Vec3 root = rest_joints[0];
  for (size_t k = 0; k < marker_names.size(); ++k) {
    const int b = s.bone_candidates[k].front();
    s.marker_bone.push_back(b);
    s.marker_offsets.push_back(rest_markers[k] - rest_joints[b]);
  }
  (void)root;
  s.report = Json{{"source", "template"}};
  s.validate();
  return s;
}

SubjectModel subject_from_model_card(const std::filesystem::path& model_dir) {
  const auto path = model_card_path(model_dir);
  if (!std::filesystem::exists(path)) throw Error::in_file(path.string(), "no model card here");
  const Json j = load_json(path);
  const ModelCard card = ModelCard::from_json(j, path.string());
  const auto& c = card.config;
  if (!card.extra.contains("rest_joints") || !card.extra["rest_joints"].is_array() ||
      static_cast<int>(card.extra["rest_joints"].size()) != c.num_joints())
    throw Error::in_file(path.string(), "the card has no extra.rest_joints (J x 3): no template skeleton");
  std::vector<Vec3> rj;
  for (const auto& p : card.extra["rest_joints"]) {
    if (!p.is_array() || p.size() != 3) throw Error::in_file(path.string(), "extra.rest_joints entries need 3 numbers");
    rj.emplace_back(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
    if (!rj.back().allFinite()) throw Error::in_file(path.string(), "extra.rest_joints has a non-finite value");
  }
  const MarkerLayout layout = MarkerLayout::builtin(c.layout.empty() ? std::string("cmu41") : c.layout);
  SubjectModel s = subject_from_rest(c.joint_names, c.parents, rj, c.marker_names, c.rest_markers, layout);
  s.report = Json{{"source", "template"}, {"model", model_dir.string()}};
  return s;
}

SubjectModel with_marker_bones(const SubjectModel& s, const std::vector<int>& bones) {
  s.validate();
  if (static_cast<int>(bones.size()) != s.markers())
    throw Error("subject: " + std::to_string(bones.size()) + " bones for " + std::to_string(s.markers()) + " markers");
  SubjectModel r = s;
  const auto rj = s.skeleton.rest_positions();
  const auto rm = s.rest_markers();
  for (int k = 0; k < s.markers(); ++k) {
    if (bones[k] < 0 || bones[k] >= s.joints())
      throw Error("subject: bone " + std::to_string(bones[k]) + " of marker " + s.marker_names[k] + " out of range");
    r.marker_bone[k] = bones[k];
    r.marker_offsets[k] = rm[k] - rj[bones[k]];
  }
  return r;
}

Json subject_to_json(const SubjectModel& s) {
  Json parents = Json::array(), offsets = Json::array(), lengths = Json::array(), bones = Json::array(),
       moff = Json::array();
  const auto bl = s.bone_lengths();
  for (int j = 0; j < s.joints(); ++j) {
    parents.push_back(s.skeleton.parent(j));
    const Vec3& o = s.skeleton.offset(j);
    offsets.push_back({o.x(), o.y(), o.z()});
    lengths.push_back(bl[j]);
  }
  for (int k = 0; k < s.markers(); ++k) {
    bones.push_back(s.skeleton.name(s.marker_bone[k]));
    moff.push_back({s.marker_offsets[k].x(), s.marker_offsets[k].y(), s.marker_offsets[k].z()});
  }
  return Json{{"joint_names", s.skeleton.names()}, {"parents", parents},       {"offsets", offsets},
              {"bone_lengths", lengths},           {"marker_names", s.marker_names}, {"marker_bone", bones},
              {"marker_offsets", moff},            {"report", s.report}};
}

}  // namespace omc
