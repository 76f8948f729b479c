#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rotation.hpp"
#include "openmocap/skeleton/joint_names.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/pose_jitter.hpp"
#include "openmocap/skeleton/retarget.hpp"

namespace omc {
namespace {

// Root -> hip (0.1 to the left) -> knee (0.4 down) -> ankle (0.4 down).
Skeleton leg_chain(double scale = 1.0) {
  Skeleton s;
  s.add_joint("Hips", -1, Vec3::Zero());
  s.add_joint("LeftUpLeg", 0, scale * Vec3(0.1, 0, 0));
  s.add_joint("LeftLeg", 1, scale * Vec3(0, 0, -0.4));
  s.add_joint("LeftFoot", 2, scale * Vec3(0, 0, -0.4));
  return s;
}

TEST(Skeleton, BuildRules) {
  Skeleton s = leg_chain();
  EXPECT_EQ(s.size(), 4);
  EXPECT_EQ(s.index_of("LeftLeg"), 2);
  EXPECT_EQ(s.children(0), std::vector<int>{1});
  EXPECT_THROW(s.index_of("Nope"), Error);
  EXPECT_THROW(s.add_joint("X", 7, Vec3::Zero()), Error);   // parent later than child
  EXPECT_THROW(s.add_joint("Y", -1, Vec3::Zero()), Error);  // second root
  EXPECT_THROW(s.add_joint("LeftLeg", 0, Vec3::Zero()), Error);  // duplicate
  auto rest = s.rest_positions();
  EXPECT_TRUE(rest[3].isApprox(Vec3(0.1, 0, -0.8)));
}

TEST(Kinematics, KneeBendClosedForm) {
  Skeleton s = leg_chain();
  std::vector<Quat> local(4, Quat::Identity());
  // Bend the hip 90 degrees about +X: the leg, pointing -Z, turns to +Y.
  local[1] = Quat(Eigen::AngleAxisd(kPi / 2, Vec3::UnitX()));
  Pose pose;
  forward_kinematics(s, local, Vec3(1, 2, 3), pose);
  EXPECT_TRUE(pose.positions[0].isApprox(Vec3(1, 2, 3)));
  EXPECT_TRUE(pose.positions[1].isApprox(Vec3(1.1, 2, 3)));
  EXPECT_TRUE(pose.positions[2].isApprox(Vec3(1.1, 2.4, 3), 1e-12));
  EXPECT_TRUE(pose.positions[3].isApprox(Vec3(1.1, 2.8, 3), 1e-12));
  EXPECT_TRUE(pose.rotations[3].isApprox(local[1]));
}

TEST(Kinematics, LocalFromWorldInvertsFk) {
  Skeleton s = leg_chain();
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 1);
  std::vector<Quat> local(4);
  for (auto& q : local) q = Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
  Pose pose;
  forward_kinematics(s, local, Vec3::Zero(), pose);
  std::vector<Quat> back(4);
  local_from_world(s, pose.rotations, back);
  for (int j = 0; j < 4; ++j) EXPECT_LT(back[j].angularDistance(local[j]), 1e-9);
}

TEST(Kinematics, MotionFrameAndErrors) {
  Skeleton s = leg_chain();
  Motion m = Motion::identity(2, 4, 120);
  m.root_positions[1] = Vec3(0, 0, 1);
  EXPECT_TRUE(forward_kinematics(s, m, 1).positions[3].isApprox(Vec3(0.1, 0, 0.2)));
  EXPECT_THROW(forward_kinematics(s, m, 2), Error);
  Motion wrong = Motion::identity(1, 3, 120);
  EXPECT_THROW(forward_kinematics(s, wrong, 0), Error);
}

TEST(JointNames, SchemesMapToCanonical) {
  std::vector<std::string> asf = {"root", "lhipjoint", "lfemur", "lfingers", "thorax", "upperneck"};
  EXPECT_EQ(detect_joint_naming(asf), JointNaming::Asf);
  EXPECT_EQ(canonical_joint_names(asf),
            (std::vector<std::string>{"Hips", "LHipJoint", "LeftUpLeg", "LeftHandFinger1", "Spine1", "Neck1"}));
  // 3dsMax: "LeftShoulder" is the upper arm and "Neck" is Neck1 there.
  std::vector<std::string> max = {"Hips", "LeftHip", "LeftCollar", "LeftShoulder", "Chest2", "lowerneck", "Neck",
                                  "LFingers"};
  EXPECT_EQ(detect_joint_naming(max), JointNaming::CmuMax);
  EXPECT_EQ(canonical_joint_names(max),
            (std::vector<std::string>{"Hips", "LeftUpLeg", "LeftShoulder", "LeftArm", "Spine1", "Neck", "Neck1",
                                      "LeftHandFinger1"}));
  std::vector<std::string> mb = {"Hips", "LeftUpLeg", "LeftArm", "LeftHandIndex1", "LeftShoulder"};
  EXPECT_EQ(detect_joint_naming(mb), JointNaming::Canonical);
  EXPECT_EQ(canonical_joint_names(mb)[3], "LeftHandFinger1");
  EXPECT_EQ(canonical_joint_names(mb)[4], "LeftShoulder");
  std::vector<std::string> daz = {"hip", "abdomen", "lThigh", "lShin", "lEye"};
  EXPECT_EQ(detect_joint_naming(daz), JointNaming::Daz);
  EXPECT_EQ(canonical_joint_names(daz), (std::vector<std::string>{"Hips", "LowerBack", "LeftUpLeg", "LeftLeg", "lEye"}));
  EXPECT_EQ(canonical_cmu_joints().size(), 31u);
}

TEST(Retarget, KeepsRotationsScalesRoot) {
  Skeleton src = leg_chain(1.0), dst = leg_chain(1.25);
  Motion m = Motion::identity(3, 4, 60);
  for (int f = 0; f < 3; ++f) {
    m.root_positions[f] = Vec3(f * 0.1, 0, 0.8);
    m.rotation(f, 2) = Quat(Eigen::AngleAxisd(0.3 * f, Vec3::UnitX()));
  }
  RetargetSummary sum;
  Motion out = retarget(m, src, dst, {}, &sum);
  EXPECT_NEAR(sum.root_scale, 1.25, 1e-12);
  EXPECT_EQ(sum.matched_joints, 4);
  EXPECT_TRUE(out.root_positions[2].isApprox(Vec3(0.25, 0, 1.0)));
  EXPECT_TRUE(out.rotation(2, 2).isApprox(m.rotation(2, 2)));
  EXPECT_NEAR(leg_length(dst), 1.0, 1e-12);
  // With standing root height = leg length, the target's foot is on the floor.
  Pose p = forward_kinematics(dst, out, 0);
  EXPECT_NEAR(p.positions[3].z(), 0.0, 1e-12);
}

TEST(Retarget, GroundsFeetOnTheTargetFloor) {
  // The source walks with its ankle joint 0.1 m above the floor; the target
  // stands with its root 0.9 m up, i.e. its ankle at 0.9 - 0.8 = 0.1 m.
  Skeleton src = leg_chain(1.0), dst = leg_chain(1.0);
  Motion m = Motion::identity(50, 4, 60);
  for (int f = 0; f < 50; ++f) m.root_positions[f] = Vec3(0, 0, 0.9 + (f % 5 == 0 ? 0.0 : 0.05));
  RetargetOptions o;
  o.target_rest_root_height = 1.0;  // target ankle rests at 0.2 m
  RetargetSummary sum;
  Motion out = retarget(m, src, dst, o, &sum);
  EXPECT_NEAR(sum.ground_shift, 0.1, 1e-9);
  EXPECT_NEAR(out.root_positions[0].z(), 1.0, 1e-9);
  // Without the option the path is unchanged.
  EXPECT_NEAR(retarget(m, src, dst).root_positions[0].z(), 0.9, 1e-12);
}

// 4 joints at 120 fps for 10 s: the root and the knee move, the hip (joint 1)
// never does, the ankle (3) only by 0.2 deg (under the moving threshold).
Motion walk_like_motion() {
  Motion m = Motion::identity(1200, 4, 120.0);
  for (int f = 0; f < m.frames; ++f) {
    const double t = f / m.fps;
    m.rotation(f, 0) = Quat(Eigen::AngleAxisd(0.3 * std::sin(t), Vec3::UnitZ()));
    m.rotation(f, 2) = Quat(Eigen::AngleAxisd(0.5 + 0.4 * std::sin(2 * t), Vec3::UnitX()));
    m.rotation(f, 3) = Quat(Eigen::AngleAxisd(0.2 * M_PI / 180 * std::sin(t), Vec3::UnitY()));
    m.root_positions[f] = Vec3(t, 0, 0.9);
  }
  return m;
}

TEST(PoseJitter, TurnsOnlyMovingNonRootJointsBySmoothOffsetsOfTheGivenSize) {
  const Motion m = walk_like_motion();
  PoseJitterOptions o;
  o.amplitude_deg = 10;
  o.seed = 7;
  const Motion j = jitter_pose(m, o);
  ASSERT_EQ(j.frames, m.frames);
  ASSERT_EQ(j.joints, m.joints);
  double sum_sq = 0, max_step = 0;
  for (int f = 0; f < m.frames; ++f) {
    EXPECT_EQ(j.root_positions[f], m.root_positions[f]);
    EXPECT_LT(j.rotation(f, 0).angularDistance(m.rotation(f, 0)), 1e-12);  // root
    EXPECT_LT(j.rotation(f, 1).angularDistance(m.rotation(f, 1)), 1e-12);  // never moves
    EXPECT_LT(j.rotation(f, 3).angularDistance(m.rotation(f, 3)), 1e-12);  // under the threshold
    EXPECT_NEAR(j.rotation(f, 2).norm(), 1.0, 1e-12);
    // The offset is the knee's own-frame rotation m^-1 * j.
    const Eigen::AngleAxisd offset(m.rotation(f, 2).conjugate() * j.rotation(f, 2));
    const Vec3 v = offset.angle() * offset.axis();
    sum_sq += v.squaredNorm();
    if (f > 0) {
      const Eigen::AngleAxisd prev(m.rotation(f - 1, 2).conjugate() * j.rotation(f - 1, 2));
      max_step = std::max(max_step, (v - prev.angle() * prev.axis()).norm());
    }
  }
  // Per-axis standard deviation 10 deg: RMS of the 3-vector sqrt(3) * 10 deg,
  // within what 3 random sinusoids per axis spread over 10 s.
  const double rms_deg = std::sqrt(sum_sq / m.frames) * 180 / M_PI;
  EXPECT_GT(rms_deg, 0.4 * std::sqrt(3.0) * 10);
  EXPECT_LT(rms_deg, 1.6 * std::sqrt(3.0) * 10);
  // Periods of at least 1 s: at 120 fps a frame moves the offset by at most
  // |d v / d t| / fps <= sqrt(3) * scale * 3 * 2 pi / 1 s / 120.
  const double scale = 10 * M_PI / 180 * std::sqrt(2.0 / 3);
  EXPECT_LT(max_step, std::sqrt(3.0) * scale * 3 * 2 * M_PI / 120.0 + 1e-9);
  EXPECT_GT(max_step, 0.0);

  // Deterministic in the seed; another seed, other offsets.
  EXPECT_LT(jitter_pose(m, o).rotation(600, 2).angularDistance(j.rotation(600, 2)), 1e-15);
  o.seed = 8;
  EXPECT_GT(jitter_pose(m, o).rotation(600, 2).angularDistance(j.rotation(600, 2)), 1e-6);
  // The root only when asked.
  o.jitter_root = true;
  EXPECT_GT(jitter_pose(m, o).rotation(600, 0).angularDistance(m.rotation(600, 0)), 1e-6);
}

TEST(PoseJitter, ZeroAmplitudeIsTheMotionAndBadOptionsAreErrors) {
  const Motion m = walk_like_motion();
  PoseJitterOptions o;
  const Motion same = jitter_pose(m, o);
  for (size_t i = 0; i < m.local_rotations.size(); ++i)
    EXPECT_EQ(same.local_rotations[i].coeffs(), m.local_rotations[i].coeffs());
  o.amplitude_deg = -1;
  EXPECT_THROW(jitter_pose(m, o), Error);
  o.amplitude_deg = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(jitter_pose(m, o), Error);
  o.amplitude_deg = 5;
  o.min_period_s = 0;
  EXPECT_THROW(jitter_pose(m, o), Error);
  o.min_period_s = 5, o.max_period_s = 2;
  EXPECT_THROW(jitter_pose(m, o), Error);
  o.min_period_s = 1, o.components = 0;
  EXPECT_THROW(jitter_pose(m, o), Error);
}

}  // namespace
}  // namespace omc
