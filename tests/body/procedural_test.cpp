#include <gtest/gtest.h>

#include <map>

#include "body_test_util.hpp"
#include "openmocap/body/procedural.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/skeleton/joint_names.hpp"

using namespace omc;
using omc::test::joint;

TEST(ProceduralBody, MeshSkeletonWeights) {
  auto model = make_body(BodyKind::Procedural, {"/nonexistent", {}});
  auto b = model->build();
  EXPECT_EQ(b->kind, BodyKind::Procedural);
  EXPECT_EQ(b->skeleton.names(), canonical_cmu_joints());
  EXPECT_GE(b->triangle_count(), 8000);
  EXPECT_NEAR(b->height(), 1.70, 0.03);
  EXPECT_NEAR(test::min_z(b->rest_vertices), 0.f, 1e-6f);
  test::expect_tpose(*b, 1.0);
  test::expect_symmetric(*b, 1e-6);
  test::expect_valid_weights(*b);
  // Closed surfaces: every edge used by exactly two triangles, in opposite directions.
  std::map<std::pair<int, int>, int> edges;
  for (auto& t : b->triangles)
    for (int k = 0; k < 3; ++k) ++edges[{t[k], t[(k + 1) % 3]}];
  for (auto& [e, n] : edges) {
    ASSERT_EQ(n, 1);
    ASSERT_EQ(edges.count({e.second, e.first}), 1u);
  }
  // Outward orientation: positive volume.
  double vol = 0;
  for (auto& t : b->triangles)
    vol += b->rest_vertices[t[0]].cast<double>().dot(
               b->rest_vertices[t[1]].cast<double>().cross(b->rest_vertices[t[2]].cast<double>())) / 6;
  EXPECT_GT(vol, 0.03);
  EXPECT_LT(vol, 0.15);
  std::printf("procedural default: %d vertices, %d triangles, height %.3f m, volume %.4f m^3\n", b->vertex_count(),
              b->triangle_count(), b->height(), vol);
}

TEST(ProceduralBody, ShapesChangeHeightAndGirth) {
  ProceduralModel model;
  BodyShape s;
  s.height = 0;
  auto lo = model.build(s);
  s.height = 1;
  auto hi = model.build(s);
  EXPECT_NEAR(lo->height(), 1.50, 0.03);
  EXPECT_NEAR(hi->height(), 1.90, 0.03);
  BodyShape fat;
  fat.weight = 1;
  auto f = model.build(fat);
  auto d = model.build();
  const int j = joint(*d, "LeftUpLeg");
  EXPECT_GT(f->rest_joints[j].z(), 0.0);
  // the thigh is wider: farthest vertex from the thigh axis
  auto width = [&](const BodyInstance& b) {
    float w = 0;
    for (int i = 0; i < b.vertex_count(); ++i)
      if (b.vertex_dominant_joint[i] == joint(b, "Spine")) w = std::max(w, std::abs(b.rest_vertices[i].x()));
    return w;
  };
  EXPECT_GT(width(*f), 1.1f * width(*d));
  test::expect_tpose(*hi, 1.0);
  BodyShape bad;
  bad.gender = 2;
  EXPECT_THROW(model.build(bad), Error);
}

TEST(Skinning, RestIsIdentityAndRigidMotionIsExact) {
  auto b = ProceduralModel().build();
  SkinWorkspace ws;
  skin(*b, b->rest_pose(), ws, true);
  for (int i = 0; i < b->vertex_count(); ++i) {
    ASSERT_LT((ws.vertices[i] - b->rest_vertices[i]).norm(), 1e-5f);
    ASSERT_LT((ws.normals[i] - b->rest_normals[i]).norm(), 1e-4f);
  }
  // Whole-body rigid motion: root rotation + translation.
  std::vector<Quat> local(b->joint_count(), Quat::Identity());
  local[0] = Quat(Eigen::AngleAxisd(0.7, Vec3(0.2, 0.3, 1).normalized()));
  const Vec3 root(0.5, -1, 0.9);
  Pose pose;
  forward_kinematics(b->skeleton, local, root, pose);
  skin(*b, pose, ws);
  for (int i = 0; i < b->vertex_count(); i += 7) {
    Vec3 expect = local[0] * (b->rest_vertices[i].cast<double>() - b->rest_joints[0]) + root;
    ASSERT_LT((ws.vertices[i].cast<double>() - expect).norm(), 1e-5);
  }
  // Surface points: at rest equal to rest_point; rigid motion carries them too.
  SurfacePoint sp{100, {0.2f, 0.3f, 0.5f}, 0.01f};
  Vec3 rp = rest_point(*b, sp);
  Vec3 expect = local[0] * (rp - b->rest_joints[0]) + root;
  EXPECT_LT((skin_point(*b, sp, ws) - expect).norm(), 1e-5);
  EXPECT_NEAR((rp - rest_point(*b, {100, {0.2f, 0.3f, 0.5f}, 0.f})).norm(), 0.01, 1e-6);
  EXPECT_THROW(rest_point(*b, {-1, {1, 0, 0}, 0}), Error);
}

TEST(Skinning, BendingTheElbowMovesOnlyTheForearm) {
  auto b = ProceduralModel().build();
  const int fa = joint(*b, "LeftForeArm");
  std::vector<Quat> local(b->joint_count(), Quat::Identity());
  local[fa] = Quat(Eigen::AngleAxisd(kPi / 2, Vec3(0, 0, 1)));  // forearm swings to -Y... (front)
  Pose pose;
  forward_kinematics(b->skeleton, local, b->rest_joints[0], pose);
  SkinWorkspace ws;
  skin(*b, pose, ws);
  const int hand = joint(*b, "LeftHand");
  for (int i = 0; i < b->vertex_count(); ++i) {
    const int d = b->vertex_dominant_joint[i];
    const float moved = (ws.vertices[i] - b->rest_vertices[i]).norm();
    if (d == hand) { ASSERT_GT(moved, 0.1f); }
    if (d == joint(*b, "RightArm") || d == joint(*b, "LeftUpLeg") || d == joint(*b, "Head")) { ASSERT_LT(moved, 1e-6f); }
  }
  // the hand joint goes to +Y (rotation about +Z turns +X into +Y)
  EXPECT_GT(pose.positions[hand].y(), 0.2);
}

TEST(BodyFactory, DefaultFallsBackToProcedural) {
  BodyOptions o;
  o.makehuman_dir = "/nonexistent/makehuman";
  EXPECT_FALSE(makehuman_available(o.makehuman_dir));
  auto m = make_default_body(o);
  EXPECT_EQ(m->kind(), BodyKind::Procedural);
  try {
    make_body(BodyKind::MakeHuman, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/makehuman/mesh/base.obj.gz"), std::string::npos) << e.what();
  }
}

// skin_vertices has fast paths (one influence; all four slots blended
// without a branch): every vertex, with every number of influences, must
// equal the textbook LBS sum over its weights, positions and normals.
TEST(Skinning, EqualsReferenceLbsForEveryInfluenceCount) {
  auto b = ProceduralModel().build();
  std::vector<Quat> local(b->joint_count(), Quat::Identity());
  for (int j = 0; j < b->joint_count(); ++j)
    local[j] = Quat(Eigen::AngleAxisd(0.05 + 0.4 * std::sin(1.7 * j), Vec3(std::cos(j), 0.5, std::sin(2.0 * j)).normalized()));
  Pose pose;
  forward_kinematics(b->skeleton, local, Vec3(0.3, -0.2, 0.95), pose);
  SkinWorkspace ws;
  skin(*b, pose, ws, true);
  int by_count[SkinWeights::kMaxInfluences + 1] = {};
  for (int i = 0; i < b->vertex_count(); ++i) {
    Vec3 p = Vec3::Zero(), n = Vec3::Zero();
    int count = 0;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      const double w = b->weights.weights[i][k];
      if (w == 0.0) continue;
      ++count;
      const int j = b->weights.joints[i][k];
      const Mat3 R = pose.rotations[j].toRotationMatrix();
      p += w * (R * (b->rest_vertices[i].cast<double>() - b->rest_joints[j]) + pose.positions[j]);
      n += w * (R * b->rest_normals[i].cast<double>());
    }
    ++by_count[count];
    ASSERT_LT((ws.vertices[i].cast<double>() - p).norm(), 2e-5) << "vertex " << i << ", " << count << " influences";
    ASSERT_LT((ws.normals[i].cast<double>() - n.normalized()).norm(), 1e-4) << "vertex " << i;
  }
  // The body exercises the one-influence path and blended ones.
  EXPECT_GT(by_count[1], 0);
  EXPECT_GT(by_count[2] + by_count[3] + by_count[4], 0);
}

// triangle_rigid_joint marks exactly the triangles whose corners all follow
// one joint alone: posed, each such triangle is that joint's matrix applied
// to its rest corners, as a ray caster's rigid instance assumes.
TEST(Skinning, TriangleRigidJointMarksExactlyTheOneJointTriangles) {
  auto b = ProceduralModel().build();
  ASSERT_EQ(b->triangle_rigid_joint.size(), b->triangles.size());
  std::vector<Quat> local(b->joint_count(), Quat::Identity());
  for (int j = 0; j < b->joint_count(); ++j)
    local[j] = Quat(Eigen::AngleAxisd(0.1 + 0.3 * std::cos(1.3 * j), Vec3(0.5, std::sin(j), 1.0).normalized()));
  Pose pose;
  forward_kinematics(b->skeleton, local, Vec3(0.1, 0.2, 0.9), pose);
  SkinWorkspace ws;
  skin(*b, pose, ws);
  int rigid = 0;
  for (int t = 0; t < b->triangle_count(); ++t) {
    const int j = b->triangle_rigid_joint[t];
    bool one_joint = true;
    for (int v : b->triangles[t])
      one_joint = one_joint && b->weights.weights[v][1] == 0.f && b->weights.joints[v][0] == b->weights.joints[b->triangles[t][0]][0];
    ASSERT_EQ(j >= 0, one_joint) << "triangle " << t;
    if (j < 0) continue;
    ++rigid;
    ASSERT_EQ(j, b->weights.joints[b->triangles[t][0]][0]);
    const Mat34f& M = ws.joint_matrices[j];
    for (int v : b->triangles[t])
      ASSERT_LT((M.leftCols<3>() * b->rest_vertices[v] + M.col(3) - ws.vertices[v]).norm(), 1e-6f) << "vertex " << v;
  }
  // Both kinds occur on the procedural body.
  EXPECT_GT(rigid, 0);
  EXPECT_LT(rigid, b->triangle_count());
}
