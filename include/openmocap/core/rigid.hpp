#pragma once
// Rigid transforms and best-fit alignment of point sets.
#include <span>

#include "openmocap/core/types.hpp"

namespace omc {

/// x -> R x + t, R a proper rotation.
struct RigidTransform {
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();

  Vec3 operator*(const Vec3& x) const { return R * x + t; }
  RigidTransform operator*(const RigidTransform& o) const { return {R * o.R, R * o.t + t}; }
  RigidTransform inverse() const { return {R.transpose(), -(R.transpose() * t)}; }
  Eigen::Matrix4d matrix() const;
};

/// Options for kabsch().
struct KabschOptions {
  /// Allow a uniform scale (Umeyama). Off: pure rotation + translation.
  bool with_scale = false;
};

/// Result of kabsch().
struct KabschResult {
  RigidTransform transform;  ///< maps `from` onto `to`
  double scale = 1.0;        ///< 1 unless with_scale
  double rms = 0.0;          ///< root mean square residual after alignment
  bool reflection_fixed = false;  ///< the unconstrained optimum was a reflection
};

/// Least-squares rigid alignment: finds R (det +1), t minimising
/// sum_i w_i |R from_i + t - to_i|^2. A reflection is never returned: when
/// the SVD optimum has det -1 the smallest singular direction is flipped
/// (Kabsch/Umeyama). `weights` may be empty (all 1). Needs >= 3 points with
/// positive weight that are not collinear for a unique rotation; with fewer
/// it still returns the best translation and a valid rotation.
KabschResult kabsch(std::span<const Vec3> from, std::span<const Vec3> to,
                    std::span<const double> weights = {}, const KabschOptions& options = {});

}  // namespace omc
