#pragma once
// Shared checks for the body tests.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <utility>

#include "openmocap/body/body.hpp"
#include "openmocap/core/rotation.hpp"

namespace omc::test {

inline double angle_deg(const Vec3& a, const Vec3& b) {
  return rad2deg(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
}

inline int joint(const BodyInstance& b, const char* name) { return b.skeleton.index_of(name); }

/// Left/right joints mirror each other in x.
inline void expect_symmetric(const BodyInstance& b, double tol) {
  for (int j = 0; j < b.joint_count(); ++j) {
    std::string n = b.skeleton.name(j), m;
    if (n.rfind("Left", 0) == 0) m = "Right" + n.substr(4);
    else if (n == "LThumb") m = "RThumb";
    else if (n == "LHipJoint") m = "RHipJoint";
    else continue;
    const Vec3 a = b.rest_joints[j], c = b.rest_joints[b.skeleton.index_of(m)];
    EXPECT_NEAR(a.x(), -c.x(), tol) << n;
    EXPECT_NEAR(a.y(), c.y(), tol) << n;
    EXPECT_NEAR(a.z(), c.z(), tol) << n;
  }
}

inline void expect_valid_weights(const BodyInstance& b) {
  ASSERT_EQ(b.weights.size(), size_t(b.vertex_count()));
  for (int i = 0; i < b.vertex_count(); ++i) {
    float s = 0;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      s += b.weights.weights[i][k];
      ASSERT_LT(b.weights.joints[i][k], b.joint_count());
    }
    ASSERT_NEAR(s, 1.f, 1e-5f) << "vertex " << i;
    ASSERT_EQ(b.vertex_dominant_joint[i], b.weights.joints[i][0]);
  }
  ASSERT_EQ(b.triangle_dominant_joint.size(), b.triangles.size());
}

/// Arms horizontal (LeftArm -> LeftHand along +X), legs like the CMU rest.
inline void expect_tpose(const BodyInstance& b, double tol_deg) {
  const auto& J = b.rest_joints;
  EXPECT_LT(angle_deg(J[joint(b, "LeftHand")] - J[joint(b, "LeftArm")], Vec3(1, 0, 0)), tol_deg);
  EXPECT_LT(angle_deg(J[joint(b, "RightHand")] - J[joint(b, "RightArm")], Vec3(-1, 0, 0)), tol_deg);
  EXPECT_LT(angle_deg(J[joint(b, "LeftFoot")] - J[joint(b, "LeftUpLeg")], Vec3(0.34202, 0, -0.939693)), tol_deg);
  EXPECT_LT(angle_deg(J[joint(b, "Spine1")] - J[joint(b, "Hips")], Vec3(0, 0, 1)), 15.0);
}

inline float min_z(const std::vector<Vec3f>& v) {
  float m = 1e30f;
  for (auto& x : v) m = std::min(m, x.z());
  return m;
}

}  // namespace omc::test
