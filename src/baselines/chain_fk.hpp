#pragma once
// Forward kinematics along one marker's chain root..bone inside a Ceres
// functor (IK and marker calibration). Private to the baselines module.
#include <ceres/rotation.h>

namespace omc::baselines_detail {

/// On entry t = the root translation; on return t = the bone's world
/// position and W = its world orientation (w, x, y, z). q[i] is the local
/// quaternion of chain joint i (d joints); offset(i, o) writes the offset of
/// joint i (i >= 1) in its parent's frame into o[3].
template <typename T, typename Offset>
void chain_fk(T const* const* q, int d, T* t, T* W, const Offset& offset) {
  W[0] = T(1);
  W[1] = W[2] = W[3] = T(0);
  for (int i = 0; i < d; ++i) {
    if (i > 0) {
      T o[3], ro[3];
      offset(i, o);
      ceres::UnitQuaternionRotatePoint(W, o, ro);
      for (int a = 0; a < 3; ++a) t[a] += ro[a];
    }
    T Wn[4];
    ceres::QuaternionProduct(W, q[i], Wn);
    for (int a = 0; a < 4; ++a) W[a] = Wn[a];
  }
}

}  // namespace omc::baselines_detail
