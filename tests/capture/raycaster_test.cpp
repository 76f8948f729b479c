#include "openmocap/capture/raycaster.hpp"

#include <gtest/gtest.h>
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <limits>
#include <mutex>
#include <random>
#include <cmath>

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

namespace {

// A mesh of two UV spheres (rigid parts 0 and 1, 480 triangles each: both
// become instances) and a bumpy sheet that deforms (-1), plus a frame's
// motion: the spheres by an affine map each, the sheet by a wave.
struct PartsScene {
  std::vector<Vec3f> rest;
  std::vector<std::array<int, 3>> tris;
  std::vector<int> part;
  std::vector<int> vertex_part;
  void add_sphere(const Vec3f& c, float r, int id) {
    const int n = 16, base = int(rest.size());
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j < n; ++j) {
        const float th = 3.14159265f * float(i) / n, ph = 6.2831853f * float(j) / n;
        rest.push_back(c + r * Vec3f(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
        vertex_part.push_back(id);
      }
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int a = base + i * n + j, b = base + i * n + (j + 1) % n, c2 = a + n, d = b + n;
        if (i > 0) tris.push_back({a, b, d}), part.push_back(id);
        if (i < n - 1) tris.push_back({a, d, c2}), part.push_back(id);
      }
  }
  void add_sheet() {
    const int n = 12, base = int(rest.size());
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) rest.push_back(Vec3f(-2 + 4.f * i / n, 1.5f, -2 + 4.f * j / n)), vertex_part.push_back(-1);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const int a = base + i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
        tris.push_back({a, c, d}), part.push_back(-1);
        tris.push_back({a, d, b}), part.push_back(-1);
      }
  }
  PartsScene() {
    add_sphere(Vec3f(-0.8f, 0, 0), 0.6f, 0);
    add_sphere(Vec3f(0.8f, 0, 0.2f), 0.5f, 1);
    add_sheet();
  }
  std::vector<Vec3f> frame(int f) const {
    std::vector<Vec3f> v(rest.size());
    const Eigen::Matrix3f A0 = Eigen::AngleAxisf(0.3f * f, Vec3f(0, 0, 1).normalized()).toRotationMatrix();
    Eigen::Matrix3f A1 = Eigen::AngleAxisf(-0.2f * f, Vec3f(1, 1, 0).normalized()).toRotationMatrix();
    A1 *= 1.f + 0.05f * f;  // skinning matrices need not be rotations
    for (size_t i = 0; i < v.size(); ++i) {
      const Vec3f& x = rest[i];
      if (vertex_part[i] == 0) v[i] = A0 * x + Vec3f(0.1f * f, 0, 0);
      else if (vertex_part[i] == 1) v[i] = A1 * x + Vec3f(0, 0.05f * f, -0.1f * f);
      else v[i] = x + Vec3f(0, 0.3f * std::sin(float(f) + 2 * x.x()) * std::cos(x.z()), 0);
    }
    return v;
  }
};

}  // namespace

// Declaring rigid parts changes only the speed: Embree with the parts as
// instances gives the same occlusion verdicts, nearest triangles and
// distances as Embree without them and as the brute force, frame after frame.
TEST(Raycaster, RigidPartsGiveTheSameHitsAsAPlainMesh) {
  if (!embree_available()) GTEST_SKIP() << "no Embree in this build";
  const PartsScene scene;
  auto rigid = make_raycaster(RaycasterKind::Embree);
  auto plain = make_raycaster(RaycasterKind::Embree);
  auto brute = make_raycaster(RaycasterKind::BruteForce);
  rigid->set_rigid_parts(scene.part);
  brute->set_rigid_parts(scene.part);  // ignored by the brute force
  const int nv = int(scene.rest.size()), nt = int(scene.tris.size());
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  int hits = 0, occluded = 0, tested = 0;
  for (int f = 0; f < 6; ++f) {
    const std::vector<Vec3f> v = scene.frame(f);
    if (f == 0) {
      for (auto* rc : {rigid.get(), plain.get(), brute.get()}) rc->set_mesh(v.data(), nv, scene.tris.data(), nt);
    } else {
      for (auto* rc : {rigid.get(), plain.get(), brute.get()}) rc->update_vertices(v.data());
    }
    for (int r = 0; r < 400; ++r) {
      const Vec3f from = Vec3f(u(rng), u(rng), u(rng)).normalized() * 5.f;
      const Vec3f to(1.5f * u(rng), 1.5f * u(rng), 1.5f * u(rng));
      if (segment_to_nearest_edge(from, to, v.data(), scene.tris.data(), nt) < 1e-4) continue;
      ++tested;
      const bool o = brute->occluded(from, to, 1e-3f);
      occluded += o;
      EXPECT_EQ(rigid->occluded(from, to, 1e-3f), o) << "frame " << f << " ray " << r;
      EXPECT_EQ(plain->occluded(from, to, 1e-3f), o) << "frame " << f << " ray " << r;
      const Vec3f dir = (to - from).normalized();
      const RayHit hb = brute->nearest_hit(from, dir, 10.f), hr = rigid->nearest_hit(from, dir, 10.f);
      hits += hb.hit();
      EXPECT_EQ(hr.triangle, hb.triangle) << "frame " << f << " ray " << r;
      if (hb.hit() && hr.hit()) { EXPECT_NEAR(hr.t, hb.t, 1e-4f); }
    }
  }
  // The rays really meet the moved parts (no vacuous pass).
  EXPECT_GT(tested, 2000);
  EXPECT_GT(hits, tested / 4);
  EXPECT_GT(occluded, tested / 10);
}

// With rigid parts Embree reads only some vertices (vertices_read): the
// others may hold anything, here NaN, and the hits are still those of the
// whole current mesh.
TEST(Raycaster, VerticesNotReadMayBeStale) {
  if (!embree_available()) GTEST_SKIP() << "no Embree in this build";
  const PartsScene scene;
  const int nv = int(scene.rest.size()), nt = int(scene.tris.size());
  auto rigid = make_raycaster(RaycasterKind::Embree);
  auto brute = make_raycaster(RaycasterKind::BruteForce);
  rigid->set_rigid_parts(scene.part);
  rigid->set_mesh(scene.rest.data(), nv, scene.tris.data(), nt);
  brute->set_mesh(scene.rest.data(), nv, scene.tris.data(), nt);
  EXPECT_TRUE(brute->vertices_read().empty());
  const std::vector<int>& read = rigid->vertices_read();
  ASSERT_FALSE(read.empty());
  EXPECT_TRUE(std::is_sorted(read.begin(), read.end()));
  // Every sheet vertex (it deforms), and at most 5 per sphere (its map's).
  int per_part[2] = {0, 0}, sheet = 0;
  for (int i : read) (scene.vertex_part[size_t(i)] < 0 ? sheet : per_part[scene.vertex_part[size_t(i)]])++;
  EXPECT_EQ(sheet, int(std::count(scene.vertex_part.begin(), scene.vertex_part.end(), -1)));
  EXPECT_LE(per_part[0], 5);
  EXPECT_LE(per_part[1], 5);
  std::vector<char> is_read(size_t(nv), 0);
  for (int i : read) is_read[size_t(i)] = 1;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  int occluded = 0;
  for (int f = 1; f < 4; ++f) {
    const std::vector<Vec3f> v = scene.frame(f);
    std::vector<Vec3f> stale = v;
    for (int i = 0; i < nv; ++i)
      if (!is_read[size_t(i)]) stale[size_t(i)] = Vec3f::Constant(std::numeric_limits<float>::quiet_NaN());
    rigid->update_vertices(stale.data());
    brute->update_vertices(v.data());
    for (int r = 0; r < 300; ++r) {
      const Vec3f from = Vec3f(u(rng), u(rng), u(rng)).normalized() * 5.f;
      const Vec3f to(1.5f * u(rng), 1.5f * u(rng), 1.5f * u(rng));
      if (segment_to_nearest_edge(from, to, v.data(), scene.tris.data(), nt) < 1e-4) continue;
      const bool o = brute->occluded(from, to, 1e-3f);
      occluded += o;
      ASSERT_EQ(rigid->occluded(from, to, 1e-3f), o) << "frame " << f << " ray " << r;
    }
  }
  EXPECT_GT(occluded, 50);
}

TEST(Raycaster, RigidPartsAreChecked) {
  if (!embree_available()) GTEST_SKIP() << "no Embree in this build";
  const PartsScene scene;
  const int nv = int(scene.rest.size()), nt = int(scene.tris.size());
  auto rc = make_raycaster(RaycasterKind::Embree);
  // One entry short: an error naming both counts.
  rc->set_rigid_parts(std::vector<int>(scene.part.begin(), scene.part.end() - 1));
  try {
    rc->set_mesh(scene.rest.data(), nv, scene.tris.data(), nt);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(nt)), std::string::npos) << e.what();
  }
  std::vector<int> bad = scene.part;
  bad[3] = -2;
  rc->set_rigid_parts(bad);
  EXPECT_THROW(rc->set_mesh(scene.rest.data(), nv, scene.tris.data(), nt), Error);
  // A part declared rigid whose vertices then move apart: update_vertices refuses.
  rc->set_rigid_parts(scene.part);
  rc->set_mesh(scene.rest.data(), nv, scene.tris.data(), nt);
  rc->update_vertices(scene.frame(1).data());  // rigid: fine
  std::vector<Vec3f> squashed = scene.rest;
  for (size_t i = 0; i < squashed.size(); ++i)
    if (scene.vertex_part[i] == 0) squashed[i].z() *= 1.f + 0.5f * squashed[i].z();  // non-affine
  try {
    rc->update_vertices(squashed.data());
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("did not move rigidly"), std::string::npos) << e.what();
  }
  // Clearing the parts: the same motion is then a plain refit.
  rc->set_rigid_parts({});
  rc->set_mesh(scene.rest.data(), nv, scene.tris.data(), nt);
  EXPECT_NO_THROW(rc->update_vertices(squashed.data()));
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
// watertight and Embree is) and be under 0.01% of all rays. Embree runs as
// the generator runs it, with the body's rigid parts as instances; a plain
// Embree refit of the whole mesh and a fresh build must agree with it.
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
  std::atomic<std::int64_t> frames{0}, rays{0}, occluded{0}, disagree{0}, near_edge{0}, near_end{0}, refit_diff{0},
      rigid_diff{0};
  std::mutex mutex;
  double worst_edge = 0;
  std::vector<std::string> unexplained;
  for (const Take& take : takes) {
    const Motion motion = test::capture_motion(take.file);
    std::vector<int> frame_ids;
    for (int f = 1; f < motion.frames && int(frame_ids.size()) < take.max_frames; f += take.stride) frame_ids.push_back(f);
    struct W {
      std::unique_ptr<Raycaster> embree, plain, brute;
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
          w.plain = make_raycaster(RaycasterKind::Embree);
          w.brute = make_raycaster(RaycasterKind::BruteForce);
          set_body_mesh(*w.embree, *body, w.ws);
          w.plain->set_mesh(V, body->vertex_count(), body->triangles.data(), body->triangle_count());
          w.brute->set_mesh(V, body->vertex_count(), body->triangles.data(), body->triangle_count());
        } else {
          w.embree->update_vertices(V);
          w.plain->update_vertices(V);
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
            // Instances move the rigid parts by a fitted map: float round-off
            // only, so any flip must be at an edge or at the range end.
            if (w.plain->occluded(cam.position, p, vis.epsilon) != a) {
              ++rigid_diff;
              const double edge =
                  segment_to_nearest_edge(cam.position, p, V, body->triangles.data(), body->triangle_count());
              const float dist = (p - cam.position).norm();
              const RayHit h = w.plain->nearest_hit(cam.position, (p - cam.position) / dist, dist);
              if (edge >= vis.epsilon && !(h.hit() && std::abs(h.t - (dist - vis.epsilon)) < 1e-5f)) {
                std::lock_guard lock(mutex);
                unexplained.push_back("frame " + std::to_string(frame_ids[i]) + " marker " + std::to_string(k) +
                                      ": rigid instances and a plain refit disagree");
              }
            }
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
              "epsilon of an edge (farthest %.3g m), %lld at the range end, %zu unexplained; refit vs rebuild: %lld; "
              "rigid instances vs plain refit: %lld\n",
              (long long)frames, (long long)rays, 100.0 * occluded / std::max<std::int64_t>(1, rays),
              (long long)disagree, 100 * frac, (long long)near_edge, worst_edge, (long long)near_end,
              unexplained.size(), (long long)refit_diff, (long long)rigid_diff);
  for (const auto& u : unexplained) std::printf("  %s\n", u.c_str());
  EXPECT_GE(frames, 1000);
  EXPECT_GT(occluded, rays / 50);  // the body really hides markers
  EXPECT_TRUE(unexplained.empty());
  EXPECT_LT(frac, 1e-4);
  EXPECT_EQ(refit_diff, 0);
  EXPECT_LT(double(rigid_diff) / double(std::max<std::int64_t>(1, rays)), 1e-4);
}
