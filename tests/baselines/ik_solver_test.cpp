// IkSolver on a synthetic subject with known poses: exact recovery from
// clean markers, robustness to occlusion and outliers, warm start, the
// held-segment fallback and all-missing frames.
#include "openmocap/baselines/ik_solver.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "openmocap/core/error.hpp"
#include "synthetic_subject.hpp"

namespace omc {
namespace {

using test::jpe_m;
using test::markers_of;
using test::random_pose;
using test::synthetic_subject;

TEST(IkSolver, RecoversKnownPoseFromCleanMarkers) {
  const SubjectModel s = synthetic_subject(4);
  IkOptions o;
  o.max_iterations = 200;
  o.pose_prior_weight = 0;
  const IkSolver ik(s, o);
  for (unsigned seed : {1u, 2u, 3u}) {
    const IkPose truth = random_pose(s.joints(), 0.6, seed);
    const auto m = markers_of(s, truth);
    const std::vector<std::uint8_t> vis(m.size(), 1);
    const IkPose cold = ik.cold_start(m, vis);
    const IkFrameResult r = ik.solve_frame(m, vis, cold, cold, nullptr);
    ASSERT_TRUE(r.solved);
    EXPECT_TRUE(r.reason.empty()) << r.reason;
    EXPECT_LT(jpe_m(s, r.pose, truth), 1e-3) << "seed " << seed;
    const auto back = markers_of(s, r.pose);
    for (size_t k = 0; k < m.size(); ++k) EXPECT_LT((back[k] - m[k]).norm(), 1e-3);
  }
}

struct Corrupted {
  std::vector<Vec3> m;
  std::vector<std::uint8_t> vis;
};

// ~30% occluded (1 or 2 of 5 markers per bone, never below 3 visible) and
// three visible markers moved by 8-15 cm.
Corrupted corrupt(const SubjectModel& s, const std::vector<Vec3>& clean) {
  Corrupted c{clean, std::vector<std::uint8_t>(clean.size(), 1)};
  int hidden = 0;
  for (int k = 0; k < s.markers(); ++k) {
    const int bone = s.marker_bone[k], m = k % 5;
    if (m == 1 || (m == 3 && bone % 2 == 0)) {
      c.vis[k] = 0;
      c.m[k] = Vec3(std::nan(""), 0, 0);  // must be ignored, never read
      ++hidden;
    }
  }
  EXPECT_NEAR(static_cast<double>(hidden) / s.markers(), 0.3, 0.05);
  c.m[5 * 1 + 0] += Vec3(0.1, 0.05, 0);    // spine
  c.m[5 * 4 + 2] += Vec3(0, -0.15, 0.02);  // left forearm
  c.m[5 * 8 + 4] += Vec3(-0.08, 0, 0.05);  // left shin
  return c;
}

TEST(IkSolver, RobustToOcclusionAndOutliers) {
  const SubjectModel s = synthetic_subject(5);
  const IkPose truth = random_pose(s.joints(), 0.5, 11);
  const Corrupted c = corrupt(s, markers_of(s, truth));
  auto err = [&](IkOptions::Loss loss) {
    IkOptions o;
    o.loss = loss;
    o.max_iterations = 200;
    o.pose_prior_weight = 0;
    const IkSolver ik(s, o);
    const IkPose cold = ik.cold_start(c.m, c.vis);
    const IkFrameResult r = ik.solve_frame(c.m, c.vis, cold, cold, nullptr);
    EXPECT_TRUE(r.solved);
    EXPECT_TRUE(r.held.empty());
    return jpe_m(s, r.pose, truth);
  };
  const double cauchy = err(IkOptions::Loss::Cauchy), huber = err(IkOptions::Loss::Huber),
               squared = err(IkOptions::Loss::Squared);
  EXPECT_LT(cauchy, 1e-3);
  // Huber bounds an outlier's pull (scale x weight) but does not remove it.
  EXPECT_LT(huber, 5e-3);
  EXPECT_GT(squared, 2 * huber);
}

TEST(IkSolver, WarmStartNeedsFewerIterations) {
  const SubjectModel s = synthetic_subject(4);
  IkOptions o;
  o.max_iterations = 200;
  const IkSolver ik(s, o);
  const IkPose a = random_pose(s.joints(), 0.5, 21);
  IkPose b = a;  // the next frame: a small motion
  const IkPose d = random_pose(s.joints(), 0.04, 22, Vec3(0.01, 0.005, 0));
  for (int j = 0; j < s.joints(); ++j) b.local[j] = a.local[j] * d.local[j];
  b.root += d.root;
  const auto ma = markers_of(s, a), mb = markers_of(s, b);
  const std::vector<std::uint8_t> vis(ma.size(), 1);
  const IkPose ca = ik.cold_start(ma, vis);
  const IkFrameResult ra = ik.solve_frame(ma, vis, ca, ca, nullptr);
  const IkPose cb = ik.cold_start(mb, vis);
  const IkFrameResult cold = ik.solve_frame(mb, vis, cb, cb, nullptr);
  const IkFrameResult warm = ik.solve_frame(mb, vis, ra.pose, ra.pose, &ra.pose);
  EXPECT_LT(jpe_m(s, warm.pose, b), 1e-3);
  EXPECT_LT(jpe_m(s, cold.pose, b), 1e-3);
  EXPECT_LT(warm.iterations, cold.iterations) << "warm " << warm.iterations << " cold " << cold.iterations;
  // The same through solve(): frame 1 is warm-started from frame 0.
  std::vector<Vec3> pos(ma);
  pos.insert(pos.end(), mb.begin(), mb.end());
  const std::vector<std::uint8_t> v2(pos.size(), 1);
  const IkSolution sol = ik.solve(2, pos, v2);
  EXPECT_EQ(sol.iterations[1], warm.iterations);
  IkOptions oc = o;
  oc.warm_start = false;
  const IkSolution solc = IkSolver(s, oc).solve(2, pos, v2);
  EXPECT_LT(sol.iterations[1], solc.iterations[1]);
}

TEST(IkSolver, SegmentWithFewerThanThreeVisibleIsHeldAndFlagged) {
  const SubjectModel s = synthetic_subject(4);
  const IkSolver ik(s);
  const int J = s.joints();
  const int lfore = s.skeleton.index_of("LFore");
  const IkPose a = random_pose(J, 0.4, 31);
  IkPose b = random_pose(J, 0.4, 32);
  const auto ma = markers_of(s, a);
  auto mb = markers_of(s, b);
  std::vector<Vec3> pos(ma);
  pos.insert(pos.end(), mb.begin(), mb.end());
  std::vector<std::uint8_t> vis(pos.size(), 1);
  // Frame 1: two of the four left-forearm markers hidden.
  int hidden = 0;
  for (int k = 0; k < s.markers() && hidden < 2; ++k)
    if (s.marker_bone[k] == lfore) {
      vis[s.markers() + k] = 0;
      ++hidden;
    }
  const IkSolution sol = ik.solve(2, pos, vis);
  EXPECT_FALSE(sol.flagged[0]);
  ASSERT_TRUE(sol.flagged[1]);
  EXPECT_NE(sol.reasons[1].find("LFore (2)"), std::string::npos) << sol.reasons[1];
  EXPECT_EQ(sol.flagged_frames, 1);
  // Held at frame 0's solution (== the truth of frame 0).
  EXPECT_LT(sol.motion.rotation(1, lfore).angularDistance(sol.motion.rotation(0, lfore)), 1e-12);
  EXPECT_LT(sol.motion.rotation(0, lfore).angularDistance(a.local[lfore]), 1e-3);
  // Everything else still fits frame 1.
  const int larm = s.skeleton.index_of("LArm");
  EXPECT_LT(sol.motion.rotation(1, larm).angularDistance(b.local[larm]), 1e-3);

  // With an initial guess, the held segment keeps the guess instead.
  IkInitialGuess g;
  g.frames = 2;
  g.valid = {0, 1};
  g.root_positions = {Vec3::Zero(), b.root};
  g.local_rotations.assign(2 * J, Quat::Identity());
  IkPose guess1 = b;
  guess1.local[lfore] = Quat(Eigen::AngleAxisd(0.3, Vec3::UnitZ()));
  for (int j = 0; j < J; ++j) g.local_rotations[J + j] = guess1.local[j];
  const IkSolution solg = ik.solve(2, pos, vis, &g);
  ASSERT_TRUE(solg.flagged[1]);
  EXPECT_LT(solg.motion.rotation(1, lfore).angularDistance(guess1.local[lfore]), 1e-12);
  // A guess of the wrong size is refused.
  g.frames = 3;
  EXPECT_THROW(ik.solve(2, pos, vis, &g), Error);
}

TEST(IkSolver, AllMissingFramesRepeatAndAreFlagged) {
  const SubjectModel s = synthetic_subject(4);
  const IkSolver ik(s);
  const int K = s.markers(), J = s.joints();
  const IkPose a = random_pose(J, 0.3, 41), b = random_pose(J, 0.3, 42);
  std::vector<Vec3> pos;
  for (const auto* p : {&a, &a, &b, &b}) {
    const auto m = markers_of(s, *p);
    pos.insert(pos.end(), m.begin(), m.end());
  }
  std::vector<std::uint8_t> vis(pos.size(), 1);
  for (int k = 0; k < K; ++k) vis[k] = vis[3 * K + k] = 0;  // frames 0 and 3 missing
  for (int k = 0; k < K; ++k) pos[3 * K + k] = Vec3::Constant(std::nan(""));
  const IkSolution sol = ik.solve(4, pos, vis);
  EXPECT_EQ(sol.flagged_frames, 2);
  EXPECT_TRUE(sol.flagged[0] && sol.flagged[3]);
  EXPECT_NE(sol.reasons[3].find("no visible marker"), std::string::npos);
  for (const auto& p : sol.joint_positions) EXPECT_TRUE(p.allFinite());
  for (const auto& m : sol.markers_filled) EXPECT_TRUE(m.allFinite());
  for (int j = 0; j < J; ++j) {
    EXPECT_EQ(sol.joint_positions[j], sol.joint_positions[J + j]);           // leading: first solved
    EXPECT_EQ(sol.joint_positions[3 * J + j], sol.joint_positions[2 * J + j]);  // repeat previous
  }
  // Nothing visible anywhere: rest pose, every frame flagged, still finite.
  const std::vector<std::uint8_t> none(pos.size(), 0);
  const IkSolution empty = ik.solve(4, pos, none);
  EXPECT_EQ(empty.flagged_frames, 4);
  for (const auto& p : empty.joint_positions) EXPECT_TRUE(p.allFinite());
}

TEST(IkSolver, BadInputIsAnError) {
  const SubjectModel s = synthetic_subject(4);
  const IkSolver ik(s);
  std::vector<Vec3> pos(s.markers() * 2, Vec3::Zero());
  std::vector<std::uint8_t> vis(pos.size() - 1, 1);
  EXPECT_THROW(ik.solve(2, pos, vis), Error);
  SubjectModel bad = s;
  bad.marker_bone[0] = 99;
  EXPECT_THROW(IkSolver{bad}, Error);
  IkOptions o;
  o.robust_scale_m = 0;
  EXPECT_THROW(IkSolver(s, o), Error);
}

}  // namespace
}  // namespace omc
