#include "openmocap/capture/raycaster.hpp"

#include <gtest/gtest.h>
#include <tbb/enumerable_thread_specific.h>

#include <atomic>
#include <cstdio>
#include <mutex>

#include "capture_test_util.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/capture/camera_rig.hpp"
#include "openmocap/capture/visibility.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/parallel.hpp"

using namespace omc;

namespace {

std::vector<RaycasterKind> kinds() {
  std::vector<RaycasterKind> k{RaycasterKind::BruteForce};
  if (embree_available()) k.push_back(RaycasterKind::Embree);
  return k;
}

// One triangle in the plane y = 0 spanning x, z in [-1, 1]-ish.
const std::vector<Vec3f> kTri = {Vec3f(-1, 0, -1), Vec3f(1, 0, -1), Vec3f(0, 0, 1)};
const std::vector<std::array<int, 3>> kIdx = {{0, 1, 2}};

}  // namespace

TEST(Raycaster, KindsAndFactory) {
  EXPECT_EQ(parse_raycaster_kind("Embree"), RaycasterKind::Embree);
  EXPECT_EQ(parse_raycaster_kind("brute-force"), RaycasterKind::BruteForce);
  EXPECT_THROW(parse_raycaster_kind("optix"), Error);
  EXPECT_TRUE(embree_available());  // this machine has libembree-dev
  for (auto k : kinds()) EXPECT_EQ(make_raycaster(k)->kind(), k);
}

TEST(Raycaster, SingleTriangleBothFacesAndEpsilon) {
  for (auto k : kinds()) {
    SCOPED_TRACE(to_string(k));
    auto rc = make_raycaster(k);
    rc->set_mesh(kTri.data(), 3, kIdx.data(), 1);
    EXPECT_EQ(rc->triangle_count(), 1);
    const Vec3f cam(0, -3, 0);
    EXPECT_TRUE(rc->occluded(cam, Vec3f(0, 1, 0), 1e-3f));   // behind the triangle
    EXPECT_TRUE(rc->occluded(Vec3f(0, 3, 0), Vec3f(0, -1, 0), 1e-3f));  // back face too
    EXPECT_FALSE(rc->occluded(cam, Vec3f(0, -0.5f, 0), 1e-3f));  // in front of it
    EXPECT_FALSE(rc->occluded(cam, Vec3f(3, 1, 0), 1e-3f));      // beside it
    // A marker 0.5 mm behind the surface: hidden only when epsilon < 0.5 mm.
    EXPECT_FALSE(rc->occluded(cam, Vec3f(0, 0.0005f, 0), 1e-3f));
    EXPECT_TRUE(rc->occluded(cam, Vec3f(0, 0.0005f, 0), 1e-4f));
    EXPECT_FALSE(rc->occluded(cam, cam, 1e-3f));
    const RayHit h = rc->nearest_hit(cam, Vec3f(0, 1, 0), 10.f);
    ASSERT_TRUE(h.hit());
    EXPECT_NEAR(h.t, 3.f, 1e-5f);
    EXPECT_EQ(h.triangle, 0);
    EXPECT_FALSE(rc->nearest_hit(cam, Vec3f(0, 1, 0), 2.f).hit());
    EXPECT_FALSE(rc->nearest_hit(cam, Vec3f(0, -1, 0), 10.f).hit());
    // Moving the vertices (refit for Embree) moves the occluder.
    std::vector<Vec3f> moved = kTri;
    for (auto& v : moved) v.x() += 5;
    rc->update_vertices(moved.data());
    EXPECT_FALSE(rc->occluded(cam, Vec3f(0, 1, 0), 1e-3f));
    EXPECT_TRUE(rc->occluded(Vec3f(5, -3, 0), Vec3f(5, 1, 0), 1e-3f));
  }
}

// Embree gets consecutive triangles that share an edge as one quad. Every
// triangle must still be hit where it is and reported under its own index,
// whatever the pairing: two ways of splitting a quad, a pair with
// inconsistent winding (not a quad), a lone triangle, and a hole.
TEST(Raycaster, EveryTriangleIsHitUnderItsOwnIndex) {
  // A 3 x 1 strip of unit squares in the plane y = 0, x in [0, 3], z in [0, 1].
  std::vector<Vec3f> v;
  for (int i = 0; i <= 3; ++i) v.push_back(Vec3f(float(i), 0, 0)), v.push_back(Vec3f(float(i), 0, 1));
  auto lo = [](int i) { return 2 * i; };
  auto hi = [](int i) { return 2 * i + 1; };
  const std::vector<std::array<int, 3>> tris = {
      {lo(0), lo(1), hi(1)}, {lo(0), hi(1), hi(0)},  // square 0, diagonal lo0-hi1
      {lo(1), lo(2), hi(1)}, {hi(1), lo(2), hi(2)},  // square 1, the other diagonal
      {lo(2), lo(3), hi(3)}, {hi(2), lo(2), hi(3)},  // square 2, second half flipped
  };
  for (auto k : kinds()) {
    SCOPED_TRACE(to_string(k));
    auto rc = make_raycaster(k);
    rc->set_mesh(v.data(), int(v.size()), tris.data(), int(tris.size()));
    for (int t = 0; t < int(tris.size()); ++t) {
      const Vec3f c = (v[tris[t][0]] + v[tris[t][1]] + v[tris[t][2]]) / 3.f;
      const Vec3f cam = c + Vec3f(0.01f, -2.f, 0.02f);
      const RayHit h = rc->nearest_hit(cam, (c - cam).normalized(), 10.f);
      ASSERT_TRUE(h.hit()) << "triangle " << t;
      EXPECT_EQ(h.triangle, t);
      EXPECT_TRUE(rc->occluded(cam, c + Vec3f(0, 1, 0), 1e-3f)) << "triangle " << t;
    }
    // Beyond the strip, and through a point no triangle covers.
    EXPECT_FALSE(rc->occluded(Vec3f(3.5f, -2, 0.5f), Vec3f(3.5f, 1, 0.5f), 1e-3f));
    std::vector<std::array<int, 3>> holed(tris.begin(), tris.begin() + 5);
    rc->set_mesh(v.data(), int(v.size()), holed.data(), int(holed.size()));
    EXPECT_FALSE(rc->nearest_hit(Vec3f(2.2f, -2, 0.8f), Vec3f(0, 1, 0), 10.f).hit());
    EXPECT_EQ(rc->nearest_hit(Vec3f(2.8f, -2, 0.2f), Vec3f(0, 1, 0), 10.f).triangle, 4);
  }
}

TEST(Raycaster, BadMeshIsRejected) {
  for (auto k : kinds()) {
    auto rc = make_raycaster(k);
    const std::vector<std::array<int, 3>> bad = {{0, 1, 3}};
    EXPECT_THROW(rc->set_mesh(kTri.data(), 3, bad.data(), 1), Error) << to_string(k);
    if (k == RaycasterKind::Embree) { EXPECT_THROW(rc->update_vertices(kTri.data()), Error); }
  }
}

TEST(Raycaster, SegmentToNearestEdge) {
  EXPECT_NEAR(segment_to_nearest_edge(Vec3f(0, -1, -1.25f), Vec3f(0, 1, -1.25f), kTri.data(), kIdx.data(), 1), 0.25,
              1e-6);
  EXPECT_NEAR(segment_to_nearest_edge(Vec3f(-1, -1, -1), Vec3f(-1, 1, -1), kTri.data(), kIdx.data(), 1), 0.0, 1e-6);
}

// The acceptance test of the two backends: every camera-to-marker ray in the
// frustum of 12 cameras x 41 markers over >= 1,000 posed MakeHuman frames.
// Rays on which they disagree must pass within epsilon of a triangle edge
// (a ray through a shared edge or vertex, where float Möller–Trumbore is not
// watertight and Embree is) and be under 0.01% of all rays.
TEST(RaycasterAgreement, EmbreeAndMollerTrumboreAgreeOnPosedFrames) {
  OMC_REQUIRE_DATA();
  if (!embree_available()) GTEST_SKIP() << "no Embree in this build";
  const auto body = test::capture_body();
  const auto& markers = test::capture_markers();
  const CameraRig rig = CameraRig::preset("ring12");
  const VisibilityOptions vis;
  struct Take { const char* file; int stride; int max_frames; };
  const Take takes[] = {{"motions/cmu-daz/02_01.bvh", 1, 400}, {"motions/cmu-daz/02_04.bvh", 1, 500},
                        {"motions/cmu-daz/13_10.bvh", 4, 600}};
  std::atomic<std::int64_t> frames{0}, rays{0}, occluded{0}, disagree{0}, near_edge{0}, near_end{0}, refit_diff{0};
  std::mutex mutex;
  double worst_edge = 0;
  std::vector<std::string> unexplained;
  for (const Take& take : takes) {
    const Motion motion = test::capture_motion(take.file);
    std::vector<int> frame_ids;
    for (int f = 1; f < motion.frames && int(frame_ids.size()) < take.max_frames; f += take.stride) frame_ids.push_back(f);
    struct W {
      std::unique_ptr<Raycaster> embree, brute;
      SkinWorkspace ws;
      Pose pose;
      std::vector<Vec3> m;
    };
    tbb::enumerable_thread_specific<W> ws;
    parallel_for_blocks(std::int64_t(frame_ids.size()), 32, [&](std::int64_t b, std::int64_t e) {
      W& w = ws.local();
      for (std::int64_t i = b; i < e; ++i) {
        forward_kinematics(body->skeleton, motion, frame_ids[i], w.pose);
        skin(*body, w.pose, w.ws);
        skin_markers(markers, w.ws, w.m);
        const Vec3f* V = w.ws.vertices.data();
        if (!w.embree) {
          w.embree = make_raycaster(RaycasterKind::Embree);
          w.brute = make_raycaster(RaycasterKind::BruteForce);
          w.embree->set_mesh(V, body->vertex_count(), body->triangles.data(), body->triangle_count());
          w.brute->set_mesh(V, body->vertex_count(), body->triangles.data(), body->triangle_count());
        } else {
          w.embree->update_vertices(V);
          w.brute->update_vertices(V);
        }
        std::unique_ptr<Raycaster> fresh;
        if (i % 50 == 0) {  // refit == rebuild
          fresh = make_raycaster(RaycasterKind::Embree);
          fresh->set_mesh(V, body->vertex_count(), body->triangles.data(), body->triangle_count());
        }
        ++frames;
        for (const CameraView& cam : rig.views())
          for (size_t k = 0; k < w.m.size(); ++k) {
            const Vec3f p = w.m[k].cast<float>();
            if (!cam.sees(p)) continue;
            ++rays;
            const bool a = w.embree->occluded(cam.position, p, vis.epsilon);
            const bool c = w.brute->occluded(cam.position, p, vis.epsilon);
            occluded += a;
            if (fresh && fresh->occluded(cam.position, p, vis.epsilon) != a) ++refit_diff;
            if (a == c) continue;
            ++disagree;
            const double edge = segment_to_nearest_edge(cam.position, p, V, body->triangles.data(), body->triangle_count());
            // Or the nearest hit sits at the end of the tested range (t ~ distance - epsilon).
            const float dist = (p - cam.position).norm();
            const RayHit h = w.brute->nearest_hit(cam.position, (p - cam.position) / dist, dist);
            const bool at_end = h.hit() && std::abs(h.t - (dist - vis.epsilon)) < 1e-5f;
            std::lock_guard lock(mutex);
            if (edge < vis.epsilon) {
              ++near_edge;
              worst_edge = std::max(worst_edge, edge);
            } else if (at_end) {
              ++near_end;
            } else {
              char buf[256];
              std::snprintf(buf, sizeof buf, "frame %d marker %zu: embree %d bruteforce %d, edge %.3g m",
                            frame_ids[i], k, int(a), int(c), edge);
              unexplained.push_back(buf);
            }
          }
      }
    });
  }
  const double frac = rays ? double(disagree) / double(rays) : 0;
  std::printf("agreement: %lld frames, %lld rays (%.2f%% occluded), %lld disagreements (%.5f%%): %lld within "
              "epsilon of an edge (farthest %.3g m), %lld at the range end, %zu unexplained; refit vs rebuild: %lld\n",
              (long long)frames, (long long)rays, 100.0 * occluded / std::max<std::int64_t>(1, rays),
              (long long)disagree, 100 * frac, (long long)near_edge, worst_edge, (long long)near_end,
              unexplained.size(), (long long)refit_diff);
  for (const auto& u : unexplained) std::printf("  %s\n", u.c_str());
  EXPECT_GE(frames, 1000);
  EXPECT_GT(occluded, rays / 50);  // the body really hides markers
  EXPECT_TRUE(unexplained.empty());
  EXPECT_LT(frac, 1e-4);
  EXPECT_EQ(refit_diff, 0);
}
