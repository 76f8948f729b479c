// Hybrid solver (network guess + fill for the IK) on a synthetic subject
// with a known smooth motion: the left arm loses all its upper-arm markers
// and 3 of its 4 forearm markers for 20 frames, 15 % random occlusion
// elsewhere, one frame loses everything. The
// "network" is the truth with noise (joints 1.5 cm, rotations ~5 deg,
// filled markers 2 cm): the hybrid must beat the IK alone (held forearm)
// and the noisy network, keep the subject's bone lengths, fit the visible
// markers, and count its fallbacks.
#include "openmocap/baselines/hybrid.hpp"

#include <gtest/gtest.h>

#include <random>

#include "openmocap/core/error.hpp"
#include "synthetic_subject.hpp"

namespace omc {
namespace {

using test::fk;
using test::random_pose;
using test::synthetic_subject;

struct Sequence {
  int frames = 0;
  std::vector<IkPose> truth;
  std::vector<Vec3f> positions;  // frames * K, NaN where missing
  std::vector<std::uint8_t> visible;
  std::vector<SolverModel::Output> network;
};

constexpr int kAllMissing = 20;

Sequence make_sequence(const SubjectModel& s) {
  Sequence q;
  q.frames = 40;
  const int K = s.markers(), J = s.joints();
  const IkPose a = random_pose(J, 0.5, 31), b = random_pose(J, 0.5, 32, Vec3(0.5, 0.1, 1.0));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int f = 0; f < q.frames; ++f) {
    const double t = 0.5 - 0.5 * std::cos(M_PI * f / (q.frames - 1));
    IkPose p;
    p.root = (1 - t) * a.root + t * b.root;
    for (int j = 0; j < J; ++j) p.local.push_back(a.local[j].slerp(t, b.local[j]));
    q.truth.push_back(p);
    const Pose pose = fk(s, p);
    std::vector<Vec3> m;
    s.markers_of_pose(pose, m);
    SolverModel::Output out;
    out.valid = f != kAllMissing;
    for (int k = 0; k < K; ++k) {
      // LArm (joint 3) loses its markers and LFore (joint 4) keeps only its
      // first one in frames 10..29: the LArm subtree has 1 visible marker.
      bool vis = u(rng) > 0.15;
      if (s.marker_bone[k] == 3 && f >= 10 && f < 30) vis = false;
      if (s.marker_bone[k] == 4 && f >= 10 && f < 30) vis = k % 4 == 0;
      if (f == 0) vis = true;
      if (f == kAllMissing) vis = false;
      q.visible.push_back(vis ? 1 : 0);
      q.positions.push_back(vis ? Vec3f(m[k].cast<float>()) : Vec3f(NAN, NAN, NAN));
      out.markers.push_back(m[k] + 0.02 / std::sqrt(3.0) * Vec3(n(rng), n(rng), n(rng)));
    }
    for (int j = 0; j < J; ++j) {
      out.joints.push_back(pose.positions[j] + 0.015 / std::sqrt(3.0) * Vec3(n(rng), n(rng), n(rng)));
      const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
      out.joint_rotations.push_back(pose.rotations[j] * Quat(Eigen::AngleAxisd(5.0 * M_PI / 180.0, axis)));
    }
    if (!out.valid) {
      out.joints.assign(J, Vec3::Zero());
      out.markers.assign(K, Vec3::Zero());
      out.joint_rotations.assign(J, Quat::Identity());
    }
    q.network.push_back(out);
  }
  return q;
}

/// Mean joint error (m) of frames*J joint positions against the truth.
double jpe(const SubjectModel& s, const Sequence& q, const std::vector<Vec3>& joints) {
  double e = 0;
  const int J = s.joints();
  for (int f = 0; f < q.frames; ++f) {
    const Pose p = fk(s, q.truth[f]);
    for (int j = 0; j < J; ++j) e += (joints[static_cast<size_t>(f) * J + j] - p.positions[j]).norm();
  }
  return e / (q.frames * J);
}

TEST(Hybrid, BeatsIkAloneAndTheNetworkWithConstantBonesAndTightFit) {
  const SubjectModel s = synthetic_subject(4);
  const Sequence q = make_sequence(s);
  const int K = s.markers(), J = s.joints();
  HybridOptions o;
  const HybridResult h = solve_hybrid(s, q.network, q.frames, q.positions, q.visible, o);

  // The IK alone, warm-started from the previous frame.
  std::vector<Vec3> pos(q.positions.size());
  for (size_t i = 0; i < pos.size(); ++i) pos[i] = q.positions[i].cast<double>();
  const IkSolution ik = IkSolver(s, o.ik).solve(q.frames, pos, q.visible);
  std::vector<Vec3> net;
  for (int f = 0; f < q.frames; ++f)
    for (int j = 0; j < J; ++j)
      net.push_back(q.network[f].valid ? q.network[f].joints[j] : q.network[f - 1].joints[j]);
  const double e_h = jpe(s, q, h.ik.joint_positions), e_ik = jpe(s, q, ik.joint_positions), e_net = jpe(s, q, net);
  EXPECT_LE(e_h, e_ik) << "hybrid " << e_h << " ik " << e_ik;
  EXPECT_LT(e_h, e_net) << "hybrid " << e_h << " network " << e_net;
  // The held arm is where the IK alone loses: the elbow (LFore's joint,
  // placed by the LArm rotation) is clearly better with the hybrid.
  double fore_h = 0, fore_ik = 0;
  for (int f = 10; f < 30; ++f) {
    if (f == kAllMissing) continue;
    const Vec3 t = fk(s, q.truth[f]).positions[4];
    fore_h += (h.ik.joint_positions[static_cast<size_t>(f) * J + 4] - t).norm();
    fore_ik += (ik.joint_positions[static_cast<size_t>(f) * J + 4] - t).norm();
  }
  EXPECT_LT(fore_h, 0.7 * fore_ik) << fore_h << " vs " << fore_ik;

  // Constant bone lengths: the subject's, every frame.
  for (int f = 0; f < q.frames; ++f)
    for (int j = 1; j < J; ++j) {
      const auto& P = h.ik.joint_positions;
      const double len = (P[static_cast<size_t>(f) * J + j] - P[static_cast<size_t>(f) * J + s.skeleton.parent(j)]).norm();
      ASSERT_NEAR(len, s.skeleton.offset(j).norm(), 1e-9) << f << " " << j;
    }
  // Visible markers fitted to a fraction of a millimetre.
  double fit = 0;
  int n_vis = 0;
  for (size_t i = 0; i < q.visible.size(); ++i)
    if (q.visible[i]) {
      fit += (h.ik.markers_filled[i] - pos[i]).norm();
      ++n_vis;
    }
  EXPECT_LT(fit / n_vis, 1e-3);

  // Counters: the all-missing frame has no network guess and is repeated;
  // the arm segments were completed by the fill, never held.
  EXPECT_EQ(h.counters.frames, q.frames);
  EXPECT_EQ(h.counters.network_invalid_frames, 1);
  EXPECT_EQ(h.counters.repeated_frames, 1);
  EXPECT_EQ(h.ik.solved[kAllMissing], 0);
  EXPECT_GE(h.counters.segments_completed_by_fill, 2 * 19);  // LArm and LFore
  EXPECT_EQ(h.counters.held_segments, 0);
  // Only the thin segments' markers are filled (7 of the arm's 8 per frame,
  // 19 frames, and the odd randomly thin segment), unless asked for all.
  std::int64_t hidden = 0;
  for (int f = 0; f < q.frames; ++f)
    for (int k = 0; k < K; ++k) hidden += (f != kAllMissing && !q.visible[static_cast<size_t>(f) * K + k]) ? 1 : 0;
  EXPECT_GE(h.counters.filled_markers, 7 * 19);
  EXPECT_LT(h.counters.filled_markers, hidden);
  HybridOptions all = o;
  all.fill_thin_segments_only = false;
  EXPECT_EQ(solve_hybrid(s, q.network, q.frames, q.positions, q.visible, all).counters.filled_markers, hidden);
  for (const auto& p : h.ik.joint_positions) ASSERT_TRUE(p.allFinite());
  // The repeated frame keeps the previous pose.
  for (int j = 0; j < J; ++j)
    EXPECT_TRUE(h.ik.joint_positions[static_cast<size_t>(kAllMissing) * J + j].isApprox(
        h.ik.joint_positions[static_cast<size_t>(kAllMissing - 1) * J + j], 1e-12));
}

TEST(Hybrid, WithoutFillTheThinSegmentIsHeldAtTheNetworkAndSaysSo) {
  const SubjectModel s = synthetic_subject(4);
  const Sequence q = make_sequence(s);
  HybridOptions o;
  o.fill_weight = 0;
  const HybridResult h = solve_hybrid(s, q.network, q.frames, q.positions, q.visible, o);
  EXPECT_EQ(h.counters.filled_markers, 0);
  EXPECT_EQ(h.counters.segments_completed_by_fill, 0);
  EXPECT_GE(h.counters.held_segments, 2 * 19);  // LArm, LFore in frames 10..29 but the empty one
  EXPECT_GE(h.counters.flagged_frames, 19);
  // Held at the network's rotation, not the previous frame's: the local
  // rotations of LArm and LFore are the network's guess.
  const int f = 15;
  const auto& out = q.network[f];
  const Quat fore = (out.joint_rotations[3].conjugate() * out.joint_rotations[4]).normalized();
  const Quat arm = (out.joint_rotations[1].conjugate() * out.joint_rotations[3]).normalized();
  EXPECT_LT(h.ik.motion.rotation(f, 4).angularDistance(fore), 1e-9);
  EXPECT_LT(h.ik.motion.rotation(f, 3).angularDistance(arm), 1e-9);
}

TEST(Hybrid, BadInputIsAnError) {
  const SubjectModel s = synthetic_subject(4);
  const Sequence q = make_sequence(s);
  std::vector<SolverModel::Output> short_net(q.network.begin(), q.network.end() - 1);
  EXPECT_THROW(solve_hybrid(s, short_net, q.frames, q.positions, q.visible), Error);
  std::vector<std::uint8_t> vis(q.visible.begin(), q.visible.end() - 1);
  EXPECT_THROW(solve_hybrid(s, q.network, q.frames, q.positions, vis), Error);
  HybridOptions o;
  o.fill_weight = -1;
  EXPECT_THROW(solve_hybrid(s, q.network, q.frames, q.positions, q.visible, o), Error);
  // Every frame missing: no NaN, every frame repeated.
  std::vector<std::uint8_t> none(q.visible.size(), 0);
  auto net = q.network;
  for (auto& o2 : net) o2.valid = false;
  const HybridResult h = solve_hybrid(s, net, q.frames, q.positions, none);
  EXPECT_EQ(h.counters.repeated_frames, q.frames);
  EXPECT_EQ(h.counters.network_invalid_frames, q.frames);
  for (const auto& p : h.ik.joint_positions) ASSERT_TRUE(p.allFinite());
}

}  // namespace
}  // namespace omc
