#include "openmocap/skeleton/motion.hpp"

namespace omc {

Motion Motion::identity(int frames, int joints, double fps) {
  Motion m;
  m.fps = fps;
  m.frames = frames;
  m.joints = joints;
  m.local_rotations.assign(static_cast<size_t>(frames) * joints, Quat::Identity());
  m.root_positions.assign(frames, Vec3::Zero());
  return m;
}

}  // namespace omc
