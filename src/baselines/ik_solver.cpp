#include "openmocap/baselines/ik_solver.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rigid.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "chain_fk.hpp"

namespace omc {
namespace {

// Stride of the dynamic autodiff: derivatives are evaluated this many
// parameters at a time (a chain is 3 + 4 * depth <= 3 + 4 * 10).
constexpr int kStride = 8;

// Marker k on the end of a chain root..bone: FK with the chain's constant
// offsets, minus the observed position. Blocks: root t (3), then one
// (w, x, y, z) quaternion per chain joint.
struct MarkerFk {
  std::vector<Vec3> chain_offsets;  // [i] = offset of chain[i] in chain[i-1]'s frame (i >= 1)
  Vec3 marker_offset, observed;
  double weight = 1.0;

  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    T t[3] = {p[0][0], p[0][1], p[0][2]}, W[4];
    baselines_detail::chain_fk(p + 1, static_cast<int>(chain_offsets.size()), t, W, [&](int i, T* o) {
      for (int a = 0; a < 3; ++a) o[a] = T(chain_offsets[i][a]);
    });
    const T o[3] = {T(marker_offset.x()), T(marker_offset.y()), T(marker_offset.z())};
    T ro[3];
    ceres::UnitQuaternionRotatePoint(W, o, ro);
    for (int a = 0; a < 3; ++a) r[a] = T(weight) * (t[a] + ro[a] - T(observed[a]));
    return true;
  }
};

// weight * vec(target^-1 q), sign-fixed: ~ weight * half the angle between them.
struct QuatTowards {
  double target_conj[4];
  double weight;
  QuatTowards(const double* target, double w) : weight(w) {
    target_conj[0] = target[0];
    for (int a = 1; a < 4; ++a) target_conj[a] = -target[a];
  }
  template <typename T>
  bool operator()(const T* q, T* r) const {
    const T c[4] = {T(target_conj[0]), T(target_conj[1]), T(target_conj[2]), T(target_conj[3])};
    T d[4];
    ceres::QuaternionProduct(c, q, d);
    const T s = d[0] < T(0) ? T(-weight) : T(weight);
    for (int a = 0; a < 3; ++a) r[a] = s * d[1 + a];
    return true;
  }
};

struct PointTowards {
  Vec3 target;
  double weight;
  template <typename T>
  bool operator()(const T* t, T* r) const {
    for (int a = 0; a < 3; ++a) r[a] = T(weight) * (t[a] - T(target[a]));
    return true;
  }
};

void to_wxyz(const Quat& q, double* d) {
  const Quat n = q.normalized();
  d[0] = n.w();
  d[1] = n.x();
  d[2] = n.y();
  d[3] = n.z();
}
Quat from_wxyz(const double* d) { return Quat(d[0], d[1], d[2], d[3]).normalized(); }

bool usable(const Vec3& p, std::uint8_t v) { return v != 0 && p.allFinite(); }

ceres::LossFunction* make_loss(const IkOptions& o) {
  switch (o.loss) {
    case IkOptions::Loss::Huber: return new ceres::HuberLoss(o.robust_scale_m);
    case IkOptions::Loss::Cauchy: return new ceres::CauchyLoss(o.robust_scale_m);
    case IkOptions::Loss::Squared: return nullptr;
  }
  return nullptr;
}

}  // namespace

Json IkSolution::flags_json() const {
  Json list = Json::array();
  for (int f = 0; f < frames; ++f)
    if (flagged[f]) list.push_back(Json{{"frame", f}, {"reason", reasons[f]}});
  return Json{{"flagged_frames", flagged_frames}, {"frames", frames}, {"flags", list}};
}

IkSolver::IkSolver(SubjectModel subject, IkOptions options) : subject_(std::move(subject)), options_(options) {
  // Ceres reports LM step failures through glog on stderr; a solver's
  // outcome is in its result, not in log lines.
  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 2);
  subject_.validate();
  if (options_.robust_scale_m <= 0 || !std::isfinite(options_.robust_scale_m))
    throw Error("ik: robust_scale_m must be positive");
  if (options_.max_iterations < 1) throw Error("ik: max_iterations must be >= 1");
  const int J = subject_.joints(), K = subject_.markers();
  const Skeleton& sk = subject_.skeleton;
  chain_.resize(K);
  layout_subtree_count_.assign(J, 0);
  subtree_markers_.assign(J, {});
  for (int k = 0; k < K; ++k) {
    std::vector<int> c;
    for (int j = subject_.marker_bone[k]; j >= 0; j = sk.parent(j)) c.push_back(j);
    std::reverse(c.begin(), c.end());
    if (c.size() > 10) throw Error("ik: marker " + subject_.marker_names[k] + " sits deeper than 10 joints");
    for (int j : c) {
      ++layout_subtree_count_[j];
      subtree_markers_[j].push_back(k);
    }
    chain_[k] = std::move(c);
  }
  locked_.assign(J, 0);
  if (options_.lock_zero_length_bones)
    for (int j = 1; j < J; ++j) {
      const bool carries = std::find(subject_.marker_bone.begin(), subject_.marker_bone.end(), j) !=
                           subject_.marker_bone.end();
      locked_[j] = sk.offset(j).norm() < 1e-6 && !carries;
    }
  for (int k = 0; k < K; ++k)
    if (subject_.marker_bone[k] == 0) torso_markers_.push_back(k);
  if (torso_markers_.size() < 3)
    for (int k = 0; k < K; ++k)
      if (subject_.marker_bone[k] != 0 && sk.parent(subject_.marker_bone[k]) == 0) torso_markers_.push_back(k);
}

IkPose IkSolver::rest_pose() const {
  IkPose p;
  p.local.assign(subject_.joints(), Quat::Identity());
  return p;
}

IkPose IkSolver::cold_start(std::span<const Vec3> observed, std::span<const std::uint8_t> visible) const {
  IkPose p = rest_pose();
  const int K = subject_.markers();
  const auto rest = subject_.rest_markers();
  std::vector<Vec3> from, to;
  for (int k : torso_markers_)
    if (usable(observed[k], visible[k])) {
      from.push_back(rest[k]);
      to.push_back(observed[k]);
    }
  if (from.size() < 3) {
    from.clear();
    to.clear();
    for (int k = 0; k < K; ++k)
      if (usable(observed[k], visible[k])) {
        from.push_back(rest[k]);
        to.push_back(observed[k]);
      }
  }
  if (from.empty()) return p;
  const KabschResult kr = kabsch(from, to);
  if (kr.transform.R.allFinite() && kr.transform.t.allFinite()) {
    p.local[0] = Quat(kr.transform.R).normalized();
    p.root = kr.transform.t;
  }
  return p;
}

IkFrameResult IkSolver::solve_frame(std::span<const Vec3> observed, std::span<const std::uint8_t> visible_in,
                                    const IkPose& start, const IkPose& fallback, const IkPose* previous,
                                    std::span<const double> weights) const {
  const int J = subject_.joints(), K = subject_.markers();
  if (static_cast<int>(observed.size()) != K || static_cast<int>(visible_in.size()) != K)
    throw Error("ik: a frame needs " + std::to_string(K) + " markers, got " + std::to_string(observed.size()));
  if (!weights.empty() && static_cast<int>(weights.size()) != K)
    throw Error("ik: " + std::to_string(weights.size()) + " marker weights for " + std::to_string(K) + " markers");
  // A marker of weight 0 (or a non-finite weight) is not used at all.
  std::vector<std::uint8_t> visible(visible_in.begin(), visible_in.end());
  for (int k = 0; k < K && !weights.empty(); ++k)
    if (!(weights[k] > 0) || !std::isfinite(weights[k])) visible[k] = 0;
  if (static_cast<int>(start.local.size()) != J || static_cast<int>(fallback.local.size()) != J)
    throw Error("ik: a pose needs " + std::to_string(J) + " rotations");
  IkFrameResult res;
  std::vector<int> vis_count(J, 0);
  for (int k = 0; k < K; ++k)
    if (usable(observed[k], visible[k])) {
      ++res.visible;
      for (int j : chain_[k]) ++vis_count[j];
    }
  if (res.visible == 0) {
    res.pose = fallback;
    res.reason = "no visible marker: pose repeated";
    return res;
  }
  std::vector<std::uint8_t> held(J, 0);
  std::string held_names;
  for (int j = 0; j < J; ++j) {
    if (layout_subtree_count_[j] == 0) {
      held[j] = 1;
      continue;
    }
    const int need = std::min(options_.min_segment_markers, layout_subtree_count_[j]);
    if (vis_count[j] < need) {
      held[j] = 1;
      res.held.push_back(j);
      if (!held_names.empty()) held_names += ", ";
      held_names += subject_.skeleton.name(j) + " (" + std::to_string(vis_count[j]) + ")";
    }
  }
  if (!res.held.empty())
    res.reason = "fewer than " + std::to_string(options_.min_segment_markers) +
                 " visible markers on segment: rotation kept from the fallback for " + held_names;

  std::vector<double> q(static_cast<size_t>(J) * 4);
  double t[3];
  for (int j = 0; j < J; ++j) to_wxyz(held[j] ? fallback.local[j] : start.local[j], &q[4 * j]);
  for (int j = 0; j < J; ++j)
    if (locked_[j]) {
      held[j] = 1;
      to_wxyz(Quat::Identity(), &q[4 * j]);
    }
  const Vec3 t0 = start.root.allFinite() ? start.root : fallback.root;
  for (int a = 0; a < 3; ++a) t[a] = t0[a];

  static ceres::QuaternionManifold manifold;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  problem.AddParameterBlock(t, 3);
  std::vector<std::uint8_t> added(J, 0);
  auto add_q = [&](int j) {
    if (added[j]) return;
    added[j] = 1;
    problem.AddParameterBlock(&q[4 * j], 4, &manifold);
    if (held[j]) problem.SetParameterBlockConstant(&q[4 * j]);
  };
  const Skeleton& sk = subject_.skeleton;
  // Markers below a flagged held joint (other than the root) are left out:
  // their predicted positions hang on a rotation known to be stale, and
  // they would pull the free ancestors towards it.
  std::vector<std::uint8_t> flagged_held(J, 0);
  for (int j : res.held) flagged_held[j] = 1;
  flagged_held[0] = 0;
  for (int k = 0; k < K; ++k) {
    if (!usable(observed[k], visible[k])) continue;
    const auto& c = chain_[k];
    if (std::any_of(c.begin(), c.end(), [&](int j) { return flagged_held[j] != 0; })) continue;
    auto* f = new MarkerFk;
    f->chain_offsets.resize(c.size());
    for (size_t i = 0; i < c.size(); ++i) f->chain_offsets[i] = i == 0 ? Vec3::Zero() : Vec3(sk.offset(c[i]));
    f->marker_offset = subject_.marker_offsets[k];
    f->observed = observed[k];
    if (!weights.empty()) f->weight = weights[k];
    auto* cost = new ceres::DynamicAutoDiffCostFunction<MarkerFk, kStride>(f);
    std::vector<double*> blocks{t};
    cost->AddParameterBlock(3);
    for (int j : c) {
      add_q(j);
      cost->AddParameterBlock(4);
      blocks.push_back(&q[4 * j]);
    }
    cost->SetNumResiduals(3);
    problem.AddResidualBlock(cost, make_loss(options_), blocks);
  }
  for (int j = 0; j < J; ++j) {
    if (!added[j] || held[j]) continue;
    if (options_.pose_prior_weight > 0) {
      static const double identity[4] = {1, 0, 0, 0};
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<QuatTowards, 3, 4>(
                                   new QuatTowards(identity, options_.pose_prior_weight)),
                               nullptr, &q[4 * j]);
    }
    if (options_.smoothness_weight > 0 && previous) {
      double pq[4];
      to_wxyz(previous->local[j], pq);
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<QuatTowards, 3, 4>(new QuatTowards(pq, options_.smoothness_weight)),
          nullptr, &q[4 * j]);
    }
  }
  if (options_.smoothness_weight > 0 && previous)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointTowards, 3, 3>(
                                 new PointTowards{previous->root, options_.smoothness_weight}),
                             nullptr, t);

  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // QR: a joint seen by one or two markers makes J^T J singular, where dense
  // Cholesky fails and wastes the LM step.
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options_.max_iterations;
  so.function_tolerance = options_.function_tolerance;
  so.parameter_tolerance = options_.parameter_tolerance;
  so.gradient_tolerance = 1e-10;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (int j = 0; j < J; ++j)
    if (!added[j] && !locked_[j]) to_wxyz(fallback.local[j], &q[4 * j]);

  res.pose.local.resize(J);
  bool finite = std::isfinite(summary.final_cost);
  for (int j = 0; j < J && finite; ++j) {
    res.pose.local[j] = from_wxyz(&q[4 * j]);
    finite = res.pose.local[j].coeffs().allFinite();
  }
  res.pose.root = Vec3(t[0], t[1], t[2]);
  finite = finite && res.pose.root.allFinite();
  if (!finite) {  // never hand out NaN: keep the start and say so
    res.pose = start;
    res.reason += std::string(res.reason.empty() ? "" : "; ") + "solver diverged: start pose kept";
    return res;
  }
  res.cost = summary.final_cost;
  res.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  res.solved = true;
  return res;
}

IkSolution IkSolver::solve(int frames, std::span<const Vec3> positions, std::span<const std::uint8_t> visible,
                           const IkInitialGuess* guess, std::span<const double> weights) const {
  const int J = subject_.joints(), K = subject_.markers();
  if (frames < 0 || static_cast<int64_t>(positions.size()) != static_cast<int64_t>(frames) * K ||
      positions.size() != visible.size())
    throw Error("ik: " + std::to_string(frames) + " frames of " + std::to_string(K) + " markers need " +
                std::to_string(static_cast<int64_t>(frames) * K) + " positions and visibilities, got " +
                std::to_string(positions.size()) + " and " + std::to_string(visible.size()));
  if (!weights.empty() && weights.size() != positions.size())
    throw Error("ik: " + std::to_string(weights.size()) + " marker weights for " + std::to_string(positions.size()) +
                " samples");
  if (guess) {
    if (guess->frames != frames || static_cast<int64_t>(guess->local_rotations.size()) != int64_t(frames) * J ||
        static_cast<int>(guess->root_positions.size()) != frames ||
        (!guess->valid.empty() && static_cast<int>(guess->valid.size()) != frames))
      throw Error("ik: the initial guess does not match the take (" + std::to_string(frames) + " frames, " +
                  std::to_string(J) + " joints)");
  }
  const auto t0 = std::chrono::steady_clock::now();
  IkSolution s;
  s.frames = frames;
  s.joints = J;
  s.markers = K;
  s.motion = Motion::identity(frames, J, 120.0);
  s.cost.assign(frames, 0.0);
  s.iterations.assign(frames, 0);
  s.flagged.assign(frames, 0);
  s.reasons.assign(frames, "");
  s.held_joints.assign(frames, 0);
  s.solved.assign(frames, 0);
  std::vector<IkPose> poses(frames);
  std::vector<std::uint8_t> have(frames, 0);
  IkPose prev;
  bool have_prev = false;
  for (int f = 0; f < frames; ++f) {
    const auto obs = positions.subspan(static_cast<size_t>(f) * K, K);
    const auto vis = visible.subspan(static_cast<size_t>(f) * K, K);
    IkPose g;
    bool have_guess = false;
    if (guess && (guess->valid.empty() || guess->valid[f])) {
      g.local.assign(guess->local_rotations.begin() + static_cast<int64_t>(f) * J,
                     guess->local_rotations.begin() + static_cast<int64_t>(f + 1) * J);
      g.root = guess->root_positions[f];
      have_guess = g.root.allFinite() &&
                   std::all_of(g.local.begin(), g.local.end(), [](const Quat& x) { return x.coeffs().allFinite(); });
    }
    const IkPose cold = (have_guess || (have_prev && options_.warm_start)) ? IkPose{} : cold_start(obs, vis);
    const IkPose& fallback = have_guess ? g : have_prev ? prev : cold;
    const IkPose& start = have_guess ? g : (have_prev && options_.warm_start) ? prev : cold;
    const auto w = weights.empty() ? weights : weights.subspan(static_cast<size_t>(f) * K, K);
    IkFrameResult r =
        solve_frame(obs, vis, start, fallback.local.empty() ? cold : fallback, have_prev ? &prev : nullptr, w);
    s.reasons[f] = r.reason;
    s.held_joints[f] = static_cast<int>(r.held.size());
    s.solved[f] = r.solved ? 1 : 0;
    s.cost[f] = r.cost;
    s.iterations[f] = r.iterations;
    if (r.solved || have_prev || have_guess) {
      poses[f] = r.pose;
      have[f] = 1;
      prev = r.pose;
      have_prev = true;
    }
  }
  // Frames before the first solvable one repeat it.
  int first = -1;
  for (int f = 0; f < frames && first < 0; ++f)
    if (have[f]) first = f;
  Pose pose;
  for (int f = 0; f < frames; ++f) {
    const IkPose& p = first < 0 ? (poses[f] = rest_pose()) : have[f] ? poses[f] : poses[first];
    if (!s.reasons[f].empty()) {
      s.flagged[f] = 1;
      ++s.flagged_frames;
    }
    for (int j = 0; j < J; ++j) s.motion.rotation(f, j) = p.local[j];
    s.motion.root_positions[f] = p.root;
    forward_kinematics(subject_.skeleton, p.local, p.root, pose);
    s.joint_positions.insert(s.joint_positions.end(), pose.positions.begin(), pose.positions.end());
    s.world_rotations.insert(s.world_rotations.end(), pose.rotations.begin(), pose.rotations.end());
    std::vector<Vec3> m;
    subject_.markers_of_pose(pose, m);
    s.markers_filled.insert(s.markers_filled.end(), m.begin(), m.end());
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace omc
