#include "openmocap/skeleton/kinematics.hpp"

#include "openmocap/core/error.hpp"

namespace omc {

void forward_kinematics(const Skeleton& skeleton, std::span<const Quat> local, const Vec3& root, Pose& out) {
  const int n = skeleton.size();
  if (static_cast<int>(local.size()) != n) throw Error("forward_kinematics: rotation count differs from joint count");
  out.positions.resize(n);
  out.rotations.resize(n);
  for (int j = 0; j < n; ++j) {
    const int p = skeleton.parent(j);
    if (p < 0) {
      out.rotations[j] = local[j];
      out.positions[j] = root;
    } else {
      out.rotations[j] = out.rotations[p] * local[j];
      out.positions[j] = out.positions[p] + out.rotations[p] * skeleton.offset(j);
    }
  }
}

void forward_kinematics(const Skeleton& skeleton, const Motion& motion, int frame, Pose& out) {
  if (frame < 0 || frame >= motion.frames) throw Error("forward_kinematics: frame out of range");
  if (motion.joints != skeleton.size()) throw Error("forward_kinematics: motion and skeleton differ in joint count");
  forward_kinematics(skeleton, std::span<const Quat>(motion.frame_rotations(frame), motion.joints),
                     motion.root_positions[frame], out);
}

Pose forward_kinematics(const Skeleton& skeleton, const Motion& motion, int frame) {
  Pose pose;
  forward_kinematics(skeleton, motion, frame, pose);
  return pose;
}

void local_from_world(const Skeleton& skeleton, std::span<const Quat> world, std::span<Quat> local) {
  for (int j = 0; j < skeleton.size(); ++j) {
    const int p = skeleton.parent(j);
    local[j] = p < 0 ? world[j] : (world[p].conjugate() * world[j]).normalized();
  }
}

}  // namespace omc
