#pragma once
// Rotation conversions. Memory holds unit quaternions; matrices go to npz;
// Euler angles appear only at file edges (BVH, ASF/AMC) in the file's order.
#include <array>
#include <string>
#include <string_view>

#include "openmocap/core/types.hpp"

namespace omc {

/// An Euler channel order such as "ZXY": the rotation is the product of the
/// elementary rotations in this order, R = R_{order[0]}(a0) R_{order[1]}(a1)
/// R_{order[2]}(a2), with angle a_i about the axis order[i]. This is the BVH
/// convention (channels listed left to right compose left to right) and also
/// covers ASF "axis XYZ" (fixed-axis XYZ == EulerOrder "ZYX").
struct EulerOrder {
  std::array<int, 3> axes{0, 1, 2};  ///< 0 = X, 1 = Y, 2 = Z
  /// Parses "XYZ", "zxy", ...; throws omc::Error unless it is a permutation
  /// of X, Y and Z (repeated-axis orders such as ZXZ are also accepted).
  static EulerOrder parse(std::string_view letters);
  std::string str() const;
  bool operator==(const EulerOrder&) const = default;
};

/// Elementary rotation about axis 0/1/2 by `angle` radians.
Mat3 axis_rotation(int axis, double angle);

/// Euler angles (radians, angle i about order.axes[i]) to a matrix.
Mat3 euler_to_matrix(const EulerOrder& order, const Vec3& angles);
/// Matrix to Euler angles in `order` (inverse of euler_to_matrix); in the
/// gimbal-lock case the last angle is set to 0. Angles in (-pi, pi].
Vec3 matrix_to_euler(const EulerOrder& order, const Mat3& R);

/// Rotation vector (axis * angle, radians) <-> matrix and quaternion.
Mat3 axis_angle_to_matrix(const Vec3& rotation_vector);
Vec3 matrix_to_axis_angle(const Mat3& R);

/// 6D representation (Zhou et al. 2019): the first two columns of R.
using Rot6 = Eigen::Matrix<double, 6, 1>;
Rot6 matrix_to_6d(const Mat3& R);
/// Gram-Schmidt on the two 3-vectors; always returns a proper rotation
/// (det +1). Degenerate input (parallel or zero columns) is repaired with a
/// deterministic perpendicular axis rather than producing NaN.
Mat3 rotation_from_6d(const Rot6& six);

/// Geodesic angle between two rotations, radians in [0, pi].
double geodesic_angle(const Mat3& A, const Mat3& B);

/// Nearest rotation matrix (SVD, det +1) to an arbitrary 3x3 matrix.
Mat3 orthonormalize(const Mat3& M);

inline constexpr double kPi = 3.14159265358979323846;
inline double deg2rad(double d) { return d * kPi / 180.0; }
inline double rad2deg(double r) { return r * 180.0 / kPi; }

}  // namespace omc
