#include "openmocap/baselines/calibration.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "chain_fk.hpp"

namespace omc {
namespace {

constexpr int kStride = 8;

bool usable(const Vec3f& p, std::uint8_t v) { return v != 0 && p.allFinite(); }

// Marker k of frame f: blocks root t (3), d chain quaternions (4), d - 1
// scales (1) of chain[1..], the marker offset (3). Residual in units of
// marker_sigma.
struct CalibMarker {
  std::vector<Vec3> template_offsets;  // [i] = template offset of chain[i] (i >= 1)
  Vec3 observed;
  double inv_sigma;

  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const int d = static_cast<int>(template_offsets.size());
    T t[3] = {p[0][0], p[0][1], p[0][2]}, W[4];
    baselines_detail::chain_fk(p + 1, d, t, W, [&](int i, T* o) {
      const T s = p[1 + d + (i - 1)][0];
      for (int a = 0; a < 3; ++a) o[a] = s * template_offsets[i][a];
    });
    const T* mo = p[1 + d + (d - 1)];
    T ro[3];
    ceres::UnitQuaternionRotatePoint(W, mo, ro);
    for (int a = 0; a < 3; ++a) r[a] = (t[a] + ro[a] - T(observed[a])) * T(inv_sigma);
    return true;
  }
};

template <int N>
struct Towards {
  double target[N];
  double inv_sigma;
  template <typename T>
  bool operator()(const T* x, T* r) const {
    for (int a = 0; a < N; ++a) r[a] = (x[a] - T(target[a])) * T(inv_sigma);
    return true;
  }
};

struct QuatPrior {
  double w;
  template <typename T>
  bool operator()(const T* q, T* r) const {
    const T s = q[0] < T(0) ? T(-w) : T(w);
    for (int a = 0; a < 3; ++a) r[a] = s * q[1 + a];
    return true;
  }
};

int segment_frames(const Take& take, const CalibrationOptions& o) {
  return (o.frames <= 0 || o.frames > take.frames) ? take.frames : o.frames;
}

SubjectModel from_ground_truth(const SubjectModel& tmpl, const Take& take, const CalibrationOptions& o) {
  const int J = tmpl.joints(), K = tmpl.markers();
  const int F = segment_frames(take, o);
  if (take.gt_joints.size() != static_cast<size_t>(take.frames) * J ||
      take.gt_rotations.size() != static_cast<size_t>(take.frames) * J ||
      take.gt_markers.size() != static_cast<size_t>(take.frames) * K)
    throw Error::in_file(take.source, "calibration from ground truth needs J_t, J_R and M of " + std::to_string(J) +
                                          " joints and " + std::to_string(K) +
                                          " markers (a dataset shard); this take has none or other sizes");
  if (F == 0) throw Error::in_file(take.source, "calibration: the take has no frame");
  SubjectModel s = tmpl;
  std::vector<Vec3> off(J, Vec3::Zero());
  for (int f = 0; f < F; ++f)
    for (int j = 1; j < J; ++j) {
      const int p = tmpl.skeleton.parent(j);
      const size_t b = static_cast<size_t>(f) * J;
      off[j] += take.gt_rotations[b + p].transpose() * (take.gt_joints[b + j] - take.gt_joints[b + p]);
    }
  for (int j = 1; j < J; ++j) s.skeleton.set_offset(j, off[j] / F);
  Json spread = Json::object();
  for (int k = 0; k < K; ++k) {
    std::vector<int> cand = (o.choose_bones && !tmpl.bone_candidates.empty() && !tmpl.bone_candidates[k].empty())
                                ? tmpl.bone_candidates[k]
                                : std::vector<int>{tmpl.marker_bone[k]};
    double best = 1e300;
    for (int b : cand) {
      Vec3 mean = Vec3::Zero();
      double sq = 0;
      std::vector<Vec3> l(F);
      for (int f = 0; f < F; ++f) {
        const size_t i = static_cast<size_t>(f) * J + b;
        l[f] = take.gt_rotations[i].transpose() * (take.gt_markers[static_cast<size_t>(f) * K + k] - take.gt_joints[i]);
        mean += l[f];
      }
      mean /= F;
      for (const auto& x : l) sq += (x - mean).squaredNorm();
      const double rms = std::sqrt(sq / F);
      if (rms < best) {
        best = rms;
        s.marker_bone[k] = b;
        s.marker_offsets[k] = mean;
      }
    }
    spread[tmpl.marker_names[k]] = std::round(best * 1e5) / 100.0;
  }
  s.report = Json{{"source", "ground_truth"}, {"take", take.source}, {"frames", F},
                  {"marker_offset_rms_mm", spread}};
  s.validate();
  return s;
}

// One joint problem over scales, offsets and the poses of `frames`; `poses`
// holds the initial poses and receives the solved ones.
double solve_joint(SubjectModel& s, const SubjectModel& tmpl, const Take& take, const std::vector<int>& frames,
                   std::vector<IkPose>& poses, const CalibrationOptions& o, int* iterations) {
  const int J = s.joints(), K = s.markers();
  const Skeleton& sk = tmpl.skeleton;
  std::vector<double> scale(J, 1.0);
  for (int j = 1; j < J; ++j) {
    const double tl = sk.offset(j).norm();
    scale[j] = tl > 1e-9 ? s.skeleton.offset(j).norm() / tl : 1.0;
  }
  std::vector<double> moff(static_cast<size_t>(K) * 3);
  for (int k = 0; k < K; ++k)
    for (int a = 0; a < 3; ++a) moff[3 * k + a] = s.marker_offsets[k][a];
  const int N = static_cast<int>(frames.size());
  std::vector<double> t(static_cast<size_t>(N) * 3), q(static_cast<size_t>(N) * J * 4);
  for (int n = 0; n < N; ++n) {
    for (int a = 0; a < 3; ++a) t[3 * n + a] = poses[n].root[a];
    for (int j = 0; j < J; ++j) {
      const Quat x = poses[n].local[j].normalized();
      double* d = &q[(static_cast<size_t>(n) * J + j) * 4];
      d[0] = x.w();
      d[1] = x.x();
      d[2] = x.y();
      d[3] = x.z();
    }
  }
  std::vector<std::vector<int>> chain(K);
  for (int k = 0; k < K; ++k) {
    for (int j = s.marker_bone[k]; j >= 0; j = sk.parent(j)) chain[k].push_back(j);
    std::reverse(chain[k].begin(), chain[k].end());
  }
  std::vector<int> layout_count(J, 0);
  for (int k = 0; k < K; ++k)
    for (int j : chain[k]) ++layout_count[j];
  // Zero-length bones without markers stay at rest, as in IkSolver (else the
  // root frame's twist about its one real child becomes a free gauge).
  std::vector<std::uint8_t> locked(J, 0);
  for (int j = 1; j < J; ++j)
    locked[j] = sk.offset(j).norm() < 1e-6 &&
                std::find(s.marker_bone.begin(), s.marker_bone.end(), j) == s.marker_bone.end();
  for (int n = 0; n < N; ++n)
    for (int j = 0; j < J; ++j)
      if (locked[j]) {
        double* d = &q[(static_cast<size_t>(n) * J + j) * 4];
        d[0] = 1;
        d[1] = d[2] = d[3] = 0;
      }

  static ceres::QuaternionManifold manifold;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  const double inv_sigma = 1.0 / o.marker_sigma_m;
  std::vector<std::uint8_t> scale_used(J, 0), off_used(K, 0);
  for (int n = 0; n < N; ++n) {
    const int f = frames[n];
    std::vector<std::uint8_t> qadded(J, 0);
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(f) * K + k;
      if (!usable(take.positions[i], take.visible[i])) continue;
      const auto& c = chain[k];
      const int d = static_cast<int>(c.size());
      auto* fn = new CalibMarker;
      fn->template_offsets.resize(d);
      for (int x = 1; x < d; ++x) fn->template_offsets[x] = sk.offset(c[x]);
      fn->observed = take.positions[i].cast<double>();
      fn->inv_sigma = inv_sigma;
      auto* cost = new ceres::DynamicAutoDiffCostFunction<CalibMarker, kStride>(fn);
      std::vector<double*> blocks;
      cost->AddParameterBlock(3);
      blocks.push_back(&t[3 * n]);
      for (int j : c) {
        double* qb = &q[(static_cast<size_t>(n) * J + j) * 4];
        if (!qadded[j]) {
          problem.AddParameterBlock(qb, 4, &manifold);
          if (locked[j]) problem.SetParameterBlockConstant(qb);
          qadded[j] = 1;
        }
        cost->AddParameterBlock(4);
        blocks.push_back(qb);
      }
      for (int x = 1; x < d; ++x) {
        cost->AddParameterBlock(1);
        blocks.push_back(&scale[c[x]]);
        scale_used[c[x]] = 1;
      }
      cost->AddParameterBlock(3);
      blocks.push_back(&moff[3 * k]);
      off_used[k] = 1;
      cost->SetNumResiduals(3);
      problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_m * inv_sigma), blocks);
    }
    for (int j = 0; j < J; ++j)
      if (qadded[j] && !locked[j])
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<QuatPrior, 3, 4>(new QuatPrior{0.002 * inv_sigma}),
                                 nullptr, &q[(static_cast<size_t>(n) * J + j) * 4]);
  }
  for (int j = 1; j < J; ++j)
    if (scale_used[j]) {
      auto* fn = new Towards<1>;
      fn->target[0] = 1.0;
      fn->inv_sigma = 1.0 / o.scale_sigma;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Towards<1>, 1, 1>(fn), nullptr, &scale[j]);
      problem.SetParameterLowerBound(&scale[j], 0, 0.3);
      problem.SetParameterUpperBound(&scale[j], 0, 3.0);
    }
  for (int k = 0; k < K; ++k)
    if (off_used[k]) {
      auto* fn = new Towards<3>;
      // The prior is on the template's offset re-expressed for the template
      // bone that the marker now rides on (same as the start when unchanged).
      for (int a = 0; a < 3; ++a) fn->target[a] = tmpl.marker_offsets[k][a];
      fn->inv_sigma = 1.0 / o.offset_sigma_m;
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Towards<3>, 3, 3>(fn), nullptr, &moff[3 * k]);
    }
  if (problem.NumResidualBlocks() == 0) throw Error::in_file(take.source, "calibration: no visible marker in the segment");

  FLAGS_minloglevel = std::max(FLAGS_minloglevel, 2);
  ceres::Solver::Options so;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE))
    so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  else if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE))
    so.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  else
    so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.max_iterations;
  // Tight: the offsets sit in shallow valleys (a rotation centre seen only
  // through moderate rotations) that the default tolerances stop short of.
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (!std::isfinite(summary.final_cost)) throw Error::in_file(take.source, "calibration: the joint problem diverged");
  for (int j = 1; j < J; ++j) s.skeleton.set_offset(j, scale[j] * sk.offset(j));
  for (int k = 0; k < K; ++k) s.marker_offsets[k] = Vec3(moff[3 * k], moff[3 * k + 1], moff[3 * k + 2]);
  for (int n = 0; n < N; ++n) {
    poses[n].root = Vec3(t[3 * n], t[3 * n + 1], t[3 * n + 2]);
    for (int j = 0; j < J; ++j) {
      const double* d = &q[(static_cast<size_t>(n) * J + j) * 4];
      poses[n].local[j] = Quat(d[0], d[1], d[2], d[3]).normalized();
    }
  }
  if (iterations) *iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
  s.report["termination"] = summary.message;
  return summary.final_cost;
}

SubjectModel from_markers(const SubjectModel& tmpl, const Take& take, const CalibrationOptions& o) {
  const int K = tmpl.markers();
  const int F = segment_frames(take, o);
  if (take.markers != K || take.positions.size() != static_cast<size_t>(take.frames) * K ||
      take.visible.size() != take.positions.size())
    throw Error::in_file(take.source, "calibration: the take has " + std::to_string(take.markers) +
                                          " markers, the subject " + std::to_string(K));
  if (!(o.marker_sigma_m > 0) || !(o.offset_sigma_m > 0) || !(o.scale_sigma > 0) || !(o.huber_m > 0))
    throw Error("calibration: the sigmas and the Huber scale must be positive");
  // Frames with most markers visible are the informative ones.
  std::vector<int> usable_frames;
  for (int f = 0; f < F; ++f) {
    int n = 0;
    for (int k = 0; k < K; ++k) n += usable(take.positions[static_cast<size_t>(f) * K + k], take.visible[static_cast<size_t>(f) * K + k]);
    if (n >= std::max(3, K / 2)) usable_frames.push_back(f);
  }
  if (usable_frames.empty())
    throw Error::in_file(take.source, "calibration: none of the first " + std::to_string(F) +
                                          " frames has half of the markers visible");
  const int N = std::min<int>(std::max(1, o.solve_frames), static_cast<int>(usable_frames.size()));
  std::vector<int> frames(N);
  for (int n = 0; n < N; ++n)
    frames[n] = usable_frames[static_cast<size_t>(std::llround(
        N == 1 ? 0.0 : static_cast<double>(n) * (usable_frames.size() - 1) / (N - 1)))];
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());

  const auto t0 = std::chrono::steady_clock::now();
  // Overall size first: the median ratio of observed to template distances
  // between visible markers on the same bone (pose-invariant for rigid
  // markers). A template 25% too tall would otherwise start IK in a wrong
  // basin and fight the scale prior.
  double size = 1.0;
  {
    std::vector<double> ratios;
    for (int f : frames)
      for (int a = 0; a < K; ++a)
        for (int b = a + 1; b < K; ++b) {
          if (tmpl.marker_bone[a] != tmpl.marker_bone[b]) continue;
          const size_t ia = static_cast<size_t>(f) * K + a, ib = static_cast<size_t>(f) * K + b;
          if (!usable(take.positions[ia], take.visible[ia]) || !usable(take.positions[ib], take.visible[ib])) continue;
          const double dt = (tmpl.marker_offsets[a] - tmpl.marker_offsets[b]).norm();
          if (dt < 0.03) continue;
          ratios.push_back((take.positions[ia] - take.positions[ib]).cast<double>().norm() / dt);
        }
    if (ratios.size() >= 5) {
      std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
      size = std::clamp(ratios[ratios.size() / 2], 0.5, 2.0);
    }
  }
  SubjectModel scaled = tmpl;
  for (int j = 1; j < scaled.joints(); ++j) scaled.skeleton.set_offset(j, size * tmpl.skeleton.offset(j));
  for (auto& o2 : scaled.marker_offsets) o2 *= size;
  const SubjectModel& tmpl0 = tmpl;
  (void)tmpl0;
  // Initial poses: the scaled template's IK, warm-started from frame to frame.
  IkOptions io;
  io.max_iterations = 100;
  IkSolver ik(scaled, io);
  std::vector<IkPose> poses;
  IkPose prev;
  bool have_prev = false;
  for (int f : frames) {
    std::vector<Vec3> obs(K);
    std::vector<std::uint8_t> vis(K);
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(f) * K + k;
      obs[k] = take.positions[i].cast<double>();
      vis[k] = usable(take.positions[i], take.visible[i]);
    }
    const IkPose start = have_prev ? prev : ik.cold_start(obs, vis);
    IkFrameResult r = ik.solve_frame(obs, vis, start, start, nullptr);
    poses.push_back(r.pose);
    prev = r.pose;
    have_prev = true;
  }
  SubjectModel s = scaled;
  int iterations = 0;
  double cost = solve_joint(s, scaled, take, frames, poses, o, &iterations);
  int rebound = 0;
  if (o.choose_bones && !tmpl.bone_candidates.empty()) {
    // Re-pick each marker's bone with the solved poses (the one its observed
    // positions move with best), then solve once more.
    const int J = s.joints();
    SubjectModel s2 = s;
    std::vector<Pose> fk(poses.size());
    for (size_t n = 0; n < poses.size(); ++n) forward_kinematics(s.skeleton, poses[n].local, poses[n].root, fk[n]);
    for (int k = 0; k < K; ++k) {
      double best = 1e300;
      for (int b : scaled.bone_candidates[k]) {
        Vec3 mean = Vec3::Zero();
        std::vector<Vec3> l;
        for (size_t n = 0; n < poses.size(); ++n) {
          const size_t i = static_cast<size_t>(frames[n]) * K + k;
          if (!usable(take.positions[i], take.visible[i])) continue;
          l.push_back(fk[n].rotations[b].conjugate() * (take.positions[i].cast<double>() - fk[n].positions[b]));
          mean += l.back();
        }
        if (l.empty()) break;
        mean /= static_cast<double>(l.size());
        double sq = 0;
        for (const auto& x : l) sq += (x - mean).squaredNorm();
        if (sq < best) {
          best = sq;
          s2.marker_bone[k] = b;
          s2.marker_offsets[k] = mean;
        }
      }
      if (s2.marker_bone[k] != s.marker_bone[k]) ++rebound;
    }
    (void)J;
    if (rebound > 0) {
      // The offset prior follows the marker onto its new bone: the template
      // offset re-expressed from the template rest pose.
      SubjectModel t2 = scaled;
      const auto rj = scaled.skeleton.rest_positions();
      const auto rm = scaled.rest_markers();
      for (int k = 0; k < K; ++k) {
        t2.marker_bone[k] = s2.marker_bone[k];
        t2.marker_offsets[k] = rm[k] - rj[s2.marker_bone[k]];
      }
      cost = solve_joint(s2, t2, take, frames, poses, o, &iterations);
      s = std::move(s2);
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Json term = s.report.value("termination", Json());
  s.report = Json{{"termination", term}, {"source", "markers"},   {"take", take.source},        {"segment_frames", F},
                  {"solve_frames", static_cast<int>(frames.size())}, {"final_cost", cost},
                  {"iterations", iterations}, {"bones_repicked", rebound}, {"seconds", secs},
                  {"template_size", size}};
  s.validate();
  return s;
}

}  // namespace

SubjectModel calibrate_subject(const SubjectModel& template_subject, const Take& take, const CalibrationOptions& o) {
  template_subject.validate();
  if (take.markers != template_subject.markers())
    throw Error::in_file(take.source, "calibration: the take has " + std::to_string(take.markers) +
                                          " markers, the template subject " +
                                          std::to_string(template_subject.markers()));
  return o.source == CalibrationOptions::Source::GroundTruth ? from_ground_truth(template_subject, take, o)
                                                             : from_markers(template_subject, take, o);
}

}  // namespace omc
