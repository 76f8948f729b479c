#include "openmocap/capture/visibility.hpp"

#include <gtest/gtest.h>

#include "capture_test_util.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/skeleton/kinematics.hpp"

using namespace omc;

namespace {
std::vector<RaycasterKind> kinds() {
  std::vector<RaycasterKind> k{RaycasterKind::BruteForce};
  if (embree_available()) k.push_back(RaycasterKind::Embree);
  return k;
}
}  // namespace

// Three cameras on the -y side, a wall triangle that hides the marker from
// the first one only.
TEST(Visibility, CountsAndMinCamerasWithAWall) {
  const std::vector<Camera> cams = {Camera::look_at("a", Vec3(-2, -4, 1), Vec3(0, 0, 1)),
                                    Camera::look_at("b", Vec3(0, -4, 1), Vec3(0, 0, 1)),
                                    Camera::look_at("c", Vec3(2, -4, 1), Vec3(0, 0, 1)),
                                    Camera::look_at("d", Vec3(0, 4, 1), Vec3(0, 10, 1))};  // looks away
  const CameraRig rig(cams);
  // Wall in the plane y = -2 around x = -1 (between camera a and the origin).
  const std::vector<Vec3f> v = {Vec3f(-1.3f, -2, 0.5f), Vec3f(-0.7f, -2, 0.5f), Vec3f(-1.0f, -2, 1.5f)};
  const std::vector<std::array<int, 3>> t = {{0, 1, 2}};
  const Vec3 markers[2] = {Vec3(0, 0, 1), Vec3(0, 0, 20)};  // the second is out of every view
  for (auto k : kinds()) {
    SCOPED_TRACE(to_string(k));
    auto rc = make_raycaster(k);
    rc->set_mesh(v.data(), 3, t.data(), 1);
    EXPECT_EQ(camera_marker_state(rig.views()[0], *rc, Vec3f(0, 0, 1), 1e-3f), 2);
    EXPECT_EQ(camera_marker_state(rig.views()[1], *rc, Vec3f(0, 0, 1), 1e-3f), 1);
    EXPECT_EQ(camera_marker_state(rig.views()[3], *rc, Vec3f(0, 0, 1), 1e-3f), 0);
    std::uint8_t vis[2], cnt[2];
    VisibilityOptions o;
    o.count_all_cameras = true;
    VisibilityStats s;
    for (int min : {1, 2, 3}) {
      o.min_cameras = min;
      compute_visibility(rig, *rc, markers, 2, o, vis, cnt, &s);
      EXPECT_EQ(cnt[0], 2);
      EXPECT_EQ(cnt[1], 0);
      EXPECT_EQ(vis[0], min <= 2 ? 1 : 0) << min;
      EXPECT_EQ(vis[1], 0);
    }
    EXPECT_EQ(s.frustum_tests, 3 * 2 * 4);
    EXPECT_EQ(s.rays, 3 * 3);
    EXPECT_EQ(s.occluded_rays, 3);
    // Early exit: same verdicts, fewer tests, counts are lower bounds.
    o.count_all_cameras = false;
    for (int min : {1, 2, 3}) {
      o.min_cameras = min;
      VisibilityStats e;
      compute_visibility(rig, *rc, markers, 2, o, vis, cnt, &e);
      EXPECT_EQ(vis[0], min <= 2 ? 1 : 0) << min;
      EXPECT_EQ(vis[1], 0);
      EXPECT_LE(cnt[0], 2);
      if (vis[0]) { EXPECT_EQ(cnt[0], min); }
      EXPECT_LT(e.frustum_tests, 8);
    }
  }
}

class SequenceVisibilityTest : public testing::Test {
 protected:
  void SetUp() override {
    if (!test::have_data()) GTEST_SKIP() << "shared data not found";
    body = test::capture_body();
    motion = test::capture_motion("motions/cmu-daz/02_04.bvh");  // jumping: arms cross the body
  }
  std::shared_ptr<const BodyInstance> body;
  Motion motion;
};

TEST_F(SequenceVisibilityTest, EarlyExitGivesTheSameVerdictsWithFewerRays) {
  const CameraRig rig = CameraRig::preset("ring12");
  for (auto k : kinds()) {
    SequenceVisibilityOptions o;
    o.raycaster = k;
    o.visibility.count_all_cameras = true;
    const auto all = compute_sequence_visibility(*body, test::capture_markers(), motion, rig, o);
    o.visibility.count_all_cameras = false;
    const auto fast = compute_sequence_visibility(*body, test::capture_markers(), motion, rig, o);
    ASSERT_EQ(all.visible.size(), size_t(motion.frames) * 41);
    EXPECT_EQ(all.visible, fast.visible) << to_string(k);
    for (size_t i = 0; i < all.visible.size(); ++i) {
      ASSERT_EQ(all.visible[i], all.camera_counts[i] >= 2) << i;
      ASSERT_LE(fast.camera_counts[i], all.camera_counts[i]);
      if (fast.visible[i]) { ASSERT_EQ(fast.camera_counts[i], 2); }
    }
    EXPECT_EQ(all.positions, fast.positions);
    EXPECT_LT(fast.stats.rays * 1.5, all.stats.rays);
    std::printf("%s: %.1f rays/frame with early exit, %.1f with count_all_cameras; %.2f%% markers visible\n",
                to_string(k), double(fast.stats.rays) / motion.frames, double(all.stats.rays) / motion.frames,
                100.0 * std::count(fast.visible.begin(), fast.visible.end(), 1) / fast.visible.size());
  }
}

TEST_F(SequenceVisibilityTest, ParallelEqualsSerialAndBackendsAgree) {
  const CameraRig rig = CameraRig::preset("ring12");
  SequenceVisibilityOptions o;
  o.block_frames = 16;
  const auto par = compute_sequence_visibility(*body, test::capture_markers(), motion, rig, o);
  o.serial = true;
  const auto ser = compute_sequence_visibility(*body, test::capture_markers(), motion, rig, o);
  EXPECT_EQ(par.visible, ser.visible);
  EXPECT_EQ(par.camera_counts, ser.camera_counts);
  EXPECT_EQ(par.positions, ser.positions);
  o.raycaster = RaycasterKind::BruteForce;
  o.serial = false;
  const auto bf = compute_sequence_visibility(*body, test::capture_markers(), motion, rig, o);
  std::int64_t diff = 0;
  for (size_t i = 0; i < bf.visible.size(); ++i) diff += bf.visible[i] != par.visible[i];
  EXPECT_LE(diff, 2) << "markers on which the backends disagree";
  const double hidden = double(std::count(par.visible.begin(), par.visible.end(), 0)) / par.visible.size();
  EXPECT_GT(hidden, 0.001);
  EXPECT_LT(hidden, 0.30);
}

// The generator skins only the vertices the ray caster reads after the first
// frame (track_body_mesh). That must change nothing: the same verdicts and
// camera counts as skinning every vertex of every frame.
TEST_F(SequenceVisibilityTest, SkinningOnlyTheVerticesReadChangesNothing) {
  const CameraRig rig = CameraRig::preset("ring12");
  const auto& markers = test::capture_markers();
  for (auto k : kinds()) {
    SequenceVisibilityOptions o;
    o.raycaster = k;
    o.serial = true;
    const auto tracked = compute_sequence_visibility(*body, markers, motion, rig, o);
    auto rc = make_raycaster(k);
    SkinWorkspace ws;
    Pose pose;
    std::vector<Vec3> m;
    std::vector<std::uint8_t> visible(size_t(motion.frames) * markers.size()), counts(visible.size());
    for (int f = 0; f < motion.frames; ++f) {
      forward_kinematics(body->skeleton, motion, f, pose);
      skin(*body, pose, ws);
      skin_markers(markers, ws, m);
      if (f == 0) set_body_mesh(*rc, *body, ws);
      else rc->update_vertices(ws.vertices.data());
      const size_t row = size_t(f) * markers.size();
      compute_visibility(rig, *rc, m.data(), int(m.size()), o.visibility, &visible[row], &counts[row]);
    }
    EXPECT_EQ(tracked.visible, visible) << to_string(k);
    EXPECT_EQ(tracked.camera_counts, counts) << to_string(k);
    if (k == RaycasterKind::Embree) {
      // ... while Embree really reads fewer vertices than the body has.
      EXPECT_FALSE(rc->vertices_read().empty());
      EXPECT_LT(rc->vertices_read().size(), size_t(body->vertex_count()));
    } else {
      EXPECT_TRUE(rc->vertices_read().empty());  // the brute force reads them all
    }
  }
}

TEST_F(SequenceVisibilityTest, SparseRigsHideMoreMarkers) {
  auto hidden = [&](const char* rig) {
    SequenceVisibilityOptions o;
    o.keep_markers = false;
    const auto r = compute_sequence_visibility(*body, test::capture_markers(), motion, CameraRig::preset(rig), o);
    EXPECT_TRUE(r.positions.empty());
    return double(std::count(r.visible.begin(), r.visible.end(), 0)) / r.visible.size();
  };
  const double s4 = hidden("sparse4"), r8 = hidden("ring8"), r16 = hidden("ring16");
  std::printf("hidden markers: sparse4 %.2f%%, ring8 %.2f%%, ring16 %.2f%%\n", 100 * s4, 100 * r8, 100 * r16);
  EXPECT_GT(s4, r8);
  EXPECT_GE(r8, r16);
}

TEST(SequenceVisibilityErrors, MotionOfAnotherSkeleton) {
  const auto body = test::capture_body();
  const Motion m = Motion::identity(3, body->joint_count() - 1, 120);
  EXPECT_THROW(compute_sequence_visibility(*body, {}, m, CameraRig::ring(8)), Error);
}
