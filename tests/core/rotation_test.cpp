#include "openmocap/core/rotation.hpp"

#include <gtest/gtest.h>

#include <random>

#include "openmocap/core/error.hpp"

namespace omc {
namespace {

Mat3 random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Quat q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

TEST(EulerOrder, ParsesAndRejects) {
  EXPECT_EQ(EulerOrder::parse("zxy").str(), "ZXY");
  EXPECT_EQ(EulerOrder::parse("XYZ").axes, (std::array<int, 3>{0, 1, 2}));
  EXPECT_THROW(EulerOrder::parse("XY"), Error);
  EXPECT_THROW(EulerOrder::parse("XXY"), Error);
  EXPECT_THROW(EulerOrder::parse("XAY"), Error);
}

TEST(Euler, ClosedFormSingleAxis) {
  // 90 degrees about Z maps X to Y.
  Mat3 R = euler_to_matrix(EulerOrder::parse("ZXY"), Vec3(kPi / 2, 0, 0));
  EXPECT_TRUE((R * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
  // 90 about X maps Y to Z.
  R = euler_to_matrix(EulerOrder::parse("XYZ"), Vec3(kPi / 2, 0, 0));
  EXPECT_TRUE((R * Vec3::UnitY()).isApprox(Vec3::UnitZ(), 1e-12));
}

TEST(Euler, ComposesLeftToRightLikeBvh) {
  // BVH "Zrotation Xrotation Yrotation": R = Rz * Rx * Ry.
  const Vec3 a(0.3, -0.7, 1.1);
  Mat3 expected = Eigen::AngleAxisd(a[0], Vec3::UnitZ()).toRotationMatrix() *
                  Eigen::AngleAxisd(a[1], Vec3::UnitX()).toRotationMatrix() *
                  Eigen::AngleAxisd(a[2], Vec3::UnitY()).toRotationMatrix();
  EXPECT_TRUE(euler_to_matrix(EulerOrder::parse("ZXY"), a).isApprox(expected, 1e-12));
}

TEST(Euler, RandomRoundTripEveryOrder) {
  std::mt19937 rng(7);
  const char* orders[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "ZXZ", "XYX", "YZY"};
  for (const char* o : orders) {
    auto order = EulerOrder::parse(o);
    for (int i = 0; i < 500; ++i) {
      Mat3 R = random_rotation(rng);
      Vec3 a = matrix_to_euler(order, R);
      EXPECT_TRUE(euler_to_matrix(order, a).isApprox(R, 1e-9)) << o << " sample " << i;
    }
  }
}

TEST(Euler, GimbalLockStillRoundTrips) {
  auto order = EulerOrder::parse("ZXY");
  Mat3 R = euler_to_matrix(order, Vec3(0.4, kPi / 2, 0.9));
  Vec3 a = matrix_to_euler(order, R);
  EXPECT_TRUE(euler_to_matrix(order, a).isApprox(R, 1e-9));
}

TEST(AxisAngle, ClosedFormAndRoundTrip) {
  Mat3 R = axis_angle_to_matrix(Vec3(0, 0, kPi / 2));
  EXPECT_TRUE((R * Vec3::UnitX()).isApprox(Vec3::UnitY(), 1e-12));
  EXPECT_TRUE(axis_angle_to_matrix(Vec3::Zero()).isIdentity());
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    Mat3 M = random_rotation(rng);
    EXPECT_TRUE(axis_angle_to_matrix(matrix_to_axis_angle(M)).isApprox(M, 1e-9));
  }
}

TEST(SixD, RoundTripAndGramSchmidt) {
  std::mt19937 rng(5);
  for (int i = 0; i < 200; ++i) {
    Mat3 R = random_rotation(rng);
    EXPECT_TRUE(rotation_from_6d(matrix_to_6d(R)).isApprox(R, 1e-12));
  }
  // Non-orthogonal input becomes a proper rotation with x along the first column.
  Rot6 six;
  six << 2, 0, 0, 1, 1, 0;
  Mat3 R = rotation_from_6d(six);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(R.col(0).isApprox(Vec3::UnitX()));
  EXPECT_TRUE(R.col(1).isApprox(Vec3::UnitY()));
  // Degenerate (parallel) input gives a valid rotation, never NaN.
  six << 1, 0, 0, 3, 0, 0;
  R = rotation_from_6d(six);
  EXPECT_TRUE(R.allFinite());
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
}

TEST(Geodesic, KnownAngles) {
  Mat3 A = Mat3::Identity();
  EXPECT_NEAR(geodesic_angle(A, axis_angle_to_matrix(Vec3(0.5, 0, 0))), 0.5, 1e-12);
  EXPECT_NEAR(geodesic_angle(A, axis_angle_to_matrix(Vec3(0, kPi, 0))), kPi, 1e-9);
  EXPECT_NEAR(geodesic_angle(A, A), 0.0, 1e-7);
}

TEST(Orthonormalize, NearestRotation) {
  Mat3 M = axis_angle_to_matrix(Vec3(0.2, 0.3, -0.1));
  Mat3 noisy = M + 1e-3 * Mat3::Ones();
  Mat3 R = orthonormalize(noisy);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT(geodesic_angle(R, M), 2e-3);
  // A reflection is turned into a rotation.
  Mat3 refl = Mat3::Identity();
  refl(2, 2) = -1;
  EXPECT_NEAR(orthonormalize(refl).determinant(), 1.0, 1e-12);
}

}  // namespace
}  // namespace omc
