#include "openmocap/core/rotation.hpp"

#include <Eigen/SVD>
#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc {

EulerOrder EulerOrder::parse(std::string_view letters) {
  if (letters.size() != 3)
    throw Error("Euler order '" + std::string(letters) + "' must have three axis letters (e.g. ZXY)");
  EulerOrder o;
  for (int i = 0; i < 3; ++i) {
    char c = static_cast<char>(letters[i] & ~0x20);  // upper case
    if (c < 'X' || c > 'Z')
      throw Error("Euler order '" + std::string(letters) + "': '" + std::string(1, letters[i]) +
                  "' is not X, Y or Z");
    o.axes[i] = c - 'X';
  }
  if (o.axes[0] == o.axes[1] || o.axes[1] == o.axes[2])
    throw Error("Euler order '" + std::string(letters) + "' repeats an axis in adjacent places");
  return o;
}

std::string EulerOrder::str() const {
  std::string s;
  for (int a : axes) s.push_back(static_cast<char>('X' + a));
  return s;
}

Mat3 axis_rotation(int axis, double angle) {
  return Eigen::AngleAxisd(angle, Vec3::Unit(axis)).toRotationMatrix();
}

Mat3 euler_to_matrix(const EulerOrder& order, const Vec3& angles) {
  return axis_rotation(order.axes[0], angles[0]) * axis_rotation(order.axes[1], angles[1]) *
         axis_rotation(order.axes[2], angles[2]);
}

Vec3 matrix_to_euler(const EulerOrder& order, const Mat3& R) {
  const int i = order.axes[0], j = order.axes[1], k = order.axes[2];
  Vec3 a;
  if (i != k) {
    // Tait-Bryan R = Ri(a) Rj(b) Rk(c). With parity s = +1 for cyclic (i,j,k):
    // R(i,k) = s*sin(b).
    const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
    double sb = std::clamp(s * R(i, k), -1.0, 1.0);
    a[1] = std::asin(sb);
    if (std::abs(sb) < 1.0 - 1e-12) {
      a[0] = std::atan2(-s * R(j, k), R(k, k));
      a[2] = std::atan2(-s * R(i, j), R(i, i));
    } else {
      // Gimbal lock: only a0 +/- a2 is defined; put it all in a0.
      a[2] = 0.0;
      a[0] = std::atan2(s * R(k, j), R(j, j));
    }
  } else {
    // Proper Euler R = Ri(a) Rj(b) Ri(c); m is the third axis.
    const int m = 3 - i - j;
    const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
    double cb = std::clamp(R(i, i), -1.0, 1.0);
    a[1] = std::acos(cb);
    if (std::abs(cb) < 1.0 - 1e-12) {
      a[0] = std::atan2(R(j, i), -s * R(m, i));
      a[2] = std::atan2(R(i, j), s * R(i, m));
    } else {
      a[2] = 0.0;
      a[0] = std::atan2(s * R(m, j), R(j, j));
      if (cb < 0) a[0] = std::atan2(-s * R(m, j), R(j, j));
    }
  }
  return a;
}

Mat3 axis_angle_to_matrix(const Vec3& v) {
  const double angle = v.norm();
  if (angle < 1e-15) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, v / angle).toRotationMatrix();
}

Vec3 matrix_to_axis_angle(const Mat3& R) {
  Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Rot6 matrix_to_6d(const Mat3& R) {
  Rot6 s;
  s << R.col(0), R.col(1);
  return s;
}

Mat3 rotation_from_6d(const Rot6& six) {
  Vec3 a = six.head<3>(), b = six.tail<3>();
  Vec3 x = a.norm() > 1e-12 ? Vec3(a.normalized()) : Vec3::UnitX();
  Vec3 y = b - x.dot(b) * x;
  if (y.norm() < 1e-12) {
    // b parallel to a (or zero): any perpendicular completes a rotation.
    y = x.unitOrthogonal();
  } else {
    y.normalize();
  }
  Mat3 R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = x.cross(y);
  return R;
}

double geodesic_angle(const Mat3& A, const Mat3& B) {
  double c = ((A.transpose() * B).trace() - 1.0) * 0.5;
  return std::acos(std::clamp(c, -1.0, 1.0));
}

Mat3 orthonormalize(const Mat3& M) {
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU(), V = svd.matrixV();
  Mat3 D = Mat3::Identity();
  if ((U * V.transpose()).determinant() < 0) D(2, 2) = -1.0;
  return U * D * V.transpose();
}

}  // namespace omc
