#pragma once
// Animation of a Skeleton: per frame, the local rotation of every joint
// (relative to its parent, rest = identity) and the world position of the
// root joint. Metres, seconds, Z up.
#include <vector>

#include "openmocap/core/types.hpp"

namespace omc {

struct Motion {
  double fps = 120.0;
  int frames = 0;
  int joints = 0;
  /// frames * joints local rotations, frame-major.
  std::vector<Quat> local_rotations;
  /// frames root joint world positions.
  std::vector<Vec3> root_positions;

  /// Allocates identity rotations and zero root positions.
  static Motion identity(int frames, int joints, double fps);
  Quat& rotation(int frame, int joint) { return local_rotations[static_cast<size_t>(frame) * joints + joint]; }
  const Quat& rotation(int frame, int joint) const {
    return local_rotations[static_cast<size_t>(frame) * joints + joint];
  }
  const Quat* frame_rotations(int frame) const { return &local_rotations[static_cast<size_t>(frame) * joints]; }
};

}  // namespace omc
