#pragma once
// Eigen aliases used across the code base (double precision inside;
// float only in dataset arrays).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace omc {
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;  ///< (w, x, y, z), unit
using Vec3f = Eigen::Vector3f;
}  // namespace omc
