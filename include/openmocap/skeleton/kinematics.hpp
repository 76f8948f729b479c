#pragma once
// Forward kinematics: local rotations + root position -> world joint
// positions and world rotations (joint frame to world).
#include <span>
#include <vector>

#include "openmocap/core/types.hpp"
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

/// World state of every joint for one frame. Reused between frames so the
/// per-frame path does not allocate.
struct Pose {
  std::vector<Vec3> positions;  ///< world joint positions
  std::vector<Quat> rotations;  ///< world rotations, joint frame to world
};

/// Evaluates `local` (skeleton.size() rotations) with the root at `root`.
void forward_kinematics(const Skeleton& skeleton, std::span<const Quat> local, const Vec3& root,
                        Pose& out);
/// Evaluates frame `frame` of `motion`.
void forward_kinematics(const Skeleton& skeleton, const Motion& motion, int frame, Pose& out);
Pose forward_kinematics(const Skeleton& skeleton, const Motion& motion, int frame);

/// Local rotations from world rotations (inverse of the rotation part of FK).
void local_from_world(const Skeleton& skeleton, std::span<const Quat> world, std::span<Quat> local);

}  // namespace omc
