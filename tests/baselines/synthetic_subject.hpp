#pragma once
// A small synthetic subject for the baseline tests: 11 bones (hips, spine,
// head, two arms, two legs), `per_bone` rigid markers on each at known
// offsets, and poses made by FK, so that the right answer is known exactly.
#include <cmath>
#include <random>
#include <vector>

#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/baselines/subject.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc::test {

inline SubjectModel synthetic_subject(int per_bone = 4, unsigned seed = 7) {
  SubjectModel s;
  Skeleton& k = s.skeleton;
  k.add_joint("Hips", -1, Vec3::Zero());
  k.add_joint("Spine", 0, Vec3(0, 0, 0.25));
  k.add_joint("Head", 1, Vec3(0, 0, 0.3));
  k.add_joint("LArm", 1, Vec3(0.2, 0, 0.2));
  k.add_joint("LFore", 3, Vec3(0.28, 0, 0));
  k.add_joint("RArm", 1, Vec3(-0.2, 0, 0.2));
  k.add_joint("RFore", 5, Vec3(-0.28, 0, 0));
  k.add_joint("LLeg", 0, Vec3(0.1, 0, -0.1));
  k.add_joint("LShin", 7, Vec3(0, 0, -0.42));
  k.add_joint("RLeg", 0, Vec3(-0.1, 0, -0.1));
  k.add_joint("RShin", 9, Vec3(0, 0, -0.42));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 0; j < k.size(); ++j) {
    // Along the bone towards its (first) child, off the axis by 4-8 cm.
    const auto ch = k.children(j);
    const Vec3 along = ch.empty() ? Vec3(0, 0, 0.1) : Vec3(k.offset(ch.front()));
    for (int m = 0; m < per_bone; ++m) {
      const double t = 0.15 + 0.7 * m / std::max(1, per_bone - 1);
      Vec3 side(u(rng), u(rng), u(rng));
      side -= side.dot(along.normalized()) * along.normalized();
      side = side.normalized() * (0.04 + 0.04 * std::abs(u(rng)));
      s.marker_names.push_back(k.name(j) + std::to_string(m));
      s.marker_bone.push_back(j);
      s.marker_offsets.push_back(t * along + side);
      s.bone_candidates.push_back({j});
    }
  }
  return s;
}

/// Random local rotations of at most `max_angle` rad, root at `root`.
inline IkPose random_pose(int J, double max_angle, unsigned seed, const Vec3& root = Vec3(0.3, -0.2, 1.0)) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  IkPose p;
  p.root = root;
  for (int j = 0; j < J; ++j) {
    const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
    p.local.push_back(Quat(Eigen::AngleAxisd(max_angle * std::abs(u(rng)), axis)));
  }
  return p;
}

inline std::vector<Vec3> markers_of(const SubjectModel& s, const IkPose& p) {
  Pose pose;
  forward_kinematics(s.skeleton, p.local, p.root, pose);
  std::vector<Vec3> m;
  s.markers_of_pose(pose, m);
  return m;
}

inline Pose fk(const SubjectModel& s, const IkPose& p) {
  Pose pose;
  forward_kinematics(s.skeleton, p.local, p.root, pose);
  return pose;
}

/// Mean joint position error in metres.
inline double jpe_m(const SubjectModel& s, const IkPose& a, const IkPose& b) {
  const Pose pa = fk(s, a), pb = fk(s, b);
  double e = 0;
  for (size_t j = 0; j < pa.positions.size(); ++j) e += (pa.positions[j] - pb.positions[j]).norm();
  return e / pa.positions.size();
}

/// A take of `poses` (clean markers, all visible) with ground truth.
inline Take take_of(const SubjectModel& s, const std::vector<IkPose>& poses) {
  Take t;
  t.source = "synthetic";
  t.format = "npz";
  t.frames = static_cast<int>(poses.size());
  t.markers = s.markers();
  for (const auto& p : poses) {
    const Pose pose = fk(s, p);
    std::vector<Vec3> m;
    s.markers_of_pose(pose, m);
    for (const auto& x : m) {
      t.positions.push_back(x.cast<float>());
      t.visible.push_back(1);
      t.gt_markers.push_back(x);
    }
    for (int j = 0; j < s.joints(); ++j) {
      t.gt_joints.push_back(pose.positions[j]);
      t.gt_rotations.push_back(pose.rotations[j].toRotationMatrix());
    }
  }
  return t;
}

}  // namespace omc::test
