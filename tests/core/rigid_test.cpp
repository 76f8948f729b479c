#include "openmocap/core/rigid.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "openmocap/core/rotation.hpp"

namespace omc {
namespace {

TEST(RigidTransform, ComposeAndInverse) {
  RigidTransform a{axis_angle_to_matrix(Vec3(0.1, 0.2, 0.3)), Vec3(1, 2, 3)};
  RigidTransform b{axis_angle_to_matrix(Vec3(-0.3, 0.5, 0.0)), Vec3(-1, 0, 4)};
  Vec3 x(0.3, -0.4, 2.0);
  EXPECT_TRUE(((a * b) * x).isApprox(a * (b * x), 1e-12));
  EXPECT_TRUE((a.inverse() * (a * x)).isApprox(x, 1e-12));
  EXPECT_TRUE((a.matrix().block(0, 3, 3, 1)).isApprox(a.t));
}

TEST(Kabsch, RecoversRandomTransforms) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    RigidTransform T{axis_angle_to_matrix(Vec3(n(rng), n(rng), n(rng))), Vec3(n(rng), n(rng), n(rng))};
    std::vector<Vec3> from(8), to(8);
    for (int i = 0; i < 8; ++i) {
      from[i] = Vec3(n(rng), n(rng), n(rng));
      to[i] = T * from[i];
    }
    auto r = kabsch(from, to);
    EXPECT_TRUE(r.transform.R.isApprox(T.R, 1e-9));
    EXPECT_TRUE(r.transform.t.isApprox(T.t, 1e-9));
    EXPECT_LT(r.rms, 1e-9);
    EXPECT_FALSE(r.reflection_fixed);
  }
}

TEST(Kabsch, NeverReturnsAReflection) {
  // Mirrored point set: the unconstrained optimum is a reflection.
  std::vector<Vec3> from = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  std::vector<Vec3> to;
  for (auto& p : from) to.push_back(Vec3(-p.x(), p.y(), p.z()));
  auto r = kabsch(from, to);
  EXPECT_NEAR(r.transform.R.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(r.reflection_fixed);
  EXPECT_GT(r.rms, 0.1);
}

TEST(Kabsch, WeightsIgnoreOutliers) {
  RigidTransform T{axis_angle_to_matrix(Vec3(0, 0, 0.7)), Vec3(0.5, 0, 0)};
  std::vector<Vec3> from = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {2, 2, 2}};
  std::vector<Vec3> to;
  for (auto& p : from) to.push_back(T * p);
  to[4] += Vec3(10, -10, 3);  // outlier with weight zero
  std::vector<double> w = {1, 1, 1, 1, 0};
  auto r = kabsch(from, to, w);
  EXPECT_TRUE(r.transform.R.isApprox(T.R, 1e-9));
  EXPECT_TRUE(r.transform.t.isApprox(T.t, 1e-9));
}

TEST(Kabsch, ScaleOption) {
  std::vector<Vec3> from = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<Vec3> to;
  for (auto& p : from) to.push_back(2.5 * p + Vec3(1, 1, 1));
  KabschOptions o;
  o.with_scale = true;
  auto r = kabsch(from, to, {}, o);
  EXPECT_NEAR(r.scale, 2.5, 1e-9);
  EXPECT_TRUE(r.transform.R.isIdentity(1e-9));
}

}  // namespace
}  // namespace omc
