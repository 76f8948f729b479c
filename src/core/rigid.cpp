#include "openmocap/core/rigid.hpp"

#include <Eigen/SVD>

#include "openmocap/core/error.hpp"

namespace omc {

Eigen::Matrix4d RigidTransform::matrix() const {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = R;
  M.topRightCorner<3, 1>() = t;
  return M;
}

KabschResult kabsch(std::span<const Vec3> from, std::span<const Vec3> to,
                    std::span<const double> weights, const KabschOptions& options) {
  if (from.size() != to.size()) throw Error("kabsch: point sets differ in size");
  if (!weights.empty() && weights.size() != from.size())
    throw Error("kabsch: weights differ in size from the points");
  const size_t n = from.size();
  KabschResult result;
  if (n == 0) return result;
  // Weighted Umeyama. Eigen::umeyama has no weights, and the weighted form is
  // needed for masked (occluded) points, so the few lines are written here.
  double wsum = 0;
  Vec3 mf = Vec3::Zero(), mt = Vec3::Zero();
  for (size_t i = 0; i < n; ++i) {
    double w = weights.empty() ? 1.0 : weights[i];
    wsum += w;
    mf += w * from[i];
    mt += w * to[i];
  }
  if (wsum <= 0) return result;
  mf /= wsum;
  mt /= wsum;
  Mat3 H = Mat3::Zero();
  double var_from = 0;
  for (size_t i = 0; i < n; ++i) {
    double w = weights.empty() ? 1.0 : weights[i];
    Vec3 a = from[i] - mf, b = to[i] - mt;
    H += w * b * a.transpose();
    var_from += w * a.squaredNorm();
  }
  Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) {
    D(2, 2) = -1.0;
    result.reflection_fixed = true;
  }
  Mat3 R = svd.matrixU() * D * svd.matrixV().transpose();
  double s = 1.0;
  if (options.with_scale && var_from > 0) {
    s = (svd.singularValues().asDiagonal() * D).trace() / var_from;
  }
  result.scale = s;
  result.transform.R = R;
  result.transform.t = mt - s * R * mf;
  double err = 0;
  for (size_t i = 0; i < n; ++i) {
    double w = weights.empty() ? 1.0 : weights[i];
    err += w * (s * R * from[i] + result.transform.t - to[i]).squaredNorm();
  }
  result.rms = std::sqrt(err / wsum);
  return result;
}

}  // namespace omc
