// Capture simulator speed: frames/s of the whole generator (forward
// kinematics, skinning of the MakeHuman mesh and the cmu41 markers, BVH
// refit, visibility rays with early exit) for 12 cameras x 41 markers, with
// both ray casters side by side, on all cores (parallel over frame blocks)
// and on one. Plus the parts of one frame on one core.
//
//   build/bin/bench_capture [--benchmark_filter=...]
//
// Needs the shared data (MakeHuman assets, CMU BVH); OPENMOCAP_DATA overrides.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>
#include <thread>

#include "openmocap/body/makehuman.hpp"
#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/capture/camera_rig.hpp"
#include "openmocap/capture/raycaster.hpp"
#include "openmocap/capture/visibility.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/retarget.hpp"

using namespace omc;

namespace {

struct Scene {
  std::shared_ptr<const BodyInstance> body;
  std::vector<AttachedMarker> markers;
  CameraRig rig;
  Motion motion;  // 02_01 (walk) + 02_04 (jump), retargeted onto the body
};

const Scene& scene() {
  static const Scene s = [] {
    Scene s;
    const auto data = shared_data_dir();
    s.body = MakeHumanModel(data / "body" / "makehuman").build();
    s.markers = attach_markers(*s.body, MarkerLayout::builtin("cmu41"));
    s.rig = CameraRig::preset("ring12");
    RetargetOptions ro;
    ro.target_rest_root_height = s.body->rest_joints[0].z();
    for (const char* take : {"02_01.bvh", "02_04.bvh"}) {
      MotionFile f = read_motion(data / "motions" / "cmu-daz" / take);
      Motion m = retarget(f.motion, f.skeleton, s.body->skeleton, ro);
      if (s.motion.frames == 0) {
        s.motion = m;
      } else {
        s.motion.local_rotations.insert(s.motion.local_rotations.end(), m.local_rotations.begin(),
                                        m.local_rotations.end());
        s.motion.root_positions.insert(s.motion.root_positions.end(), m.root_positions.begin(),
                                       m.root_positions.end());
        s.motion.frames += m.frames;
      }
    }
    std::printf("MakeHuman body: %d vertices, %d triangles; %d markers; rig %s with %d cameras; %d frames; %u hardware threads\n",
                s.body->vertex_count(), s.body->triangle_count(), int(s.markers.size()), s.rig.name().c_str(),
                s.rig.size(), s.motion.frames, std::thread::hardware_concurrency());
    return s;
  }();
  return s;
}

// The whole generator over the sequence. Arg 0: all cores; 1: serial.
void BM_Generator(benchmark::State& state, RaycasterKind kind) {
  const Scene& s = scene();
  SequenceVisibilityOptions o;
  o.raycaster = kind;
  o.block_frames = 64;
  o.serial = state.range(0) == 1;
  VisibilityStats stats;
  std::int64_t frames = 0;
  for (auto _ : state) {
    auto r = compute_sequence_visibility(*s.body, s.markers, s.motion, s.rig, o);
    benchmark::DoNotOptimize(r.visible.data());
    frames += r.frames;
    stats.add(r.stats);
  }
  state.SetItemsProcessed(frames);
  state.counters["frames/s"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
  state.counters["rays/frame"] = double(stats.rays) / double(std::max<std::int64_t>(1, frames));
  state.SetLabel(std::string(to_string(kind)) + (o.serial ? ", 1 thread" : ", all cores"));
}
BENCHMARK_CAPTURE(BM_Generator, embree, RaycasterKind::Embree)->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Generator, bruteforce, RaycasterKind::BruteForce)->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);

// Parts of one frame, one core.
struct FrameState {
  SkinWorkspace ws;
  Pose pose;
  std::vector<Vec3> markers;
};

void BM_PartSkinning(benchmark::State& state) {
  const Scene& s = scene();
  FrameState f;
  int i = 0;
  for (auto _ : state) {
    forward_kinematics(s.body->skeleton, s.motion, i++ % s.motion.frames, f.pose);
    compute_skinning_matrices(*s.body, f.pose, f.ws);
    skin_vertices(*s.body, f.ws);
    skin_markers(s.markers, f.ws, f.markers);
    benchmark::DoNotOptimize(f.ws.vertices.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PartSkinning)->Unit(benchmark::kMicrosecond);

void BM_PartUpdate(benchmark::State& state, RaycasterKind kind) {
  const Scene& s = scene();
  std::vector<std::vector<Vec3f>> frames;
  FrameState f;
  for (int i = 0; i < 16; ++i) {
    forward_kinematics(s.body->skeleton, s.motion, i * 37 % s.motion.frames, f.pose);
    skin(*s.body, f.pose, f.ws);
    frames.push_back(f.ws.vertices);
  }
  auto rc = make_raycaster(kind);
  const bool rigid = state.range(0) == 1;
  if (rigid) rc->set_rigid_parts(s.body->triangle_rigid_joint);
  rc->set_mesh(frames[0].data(), s.body->vertex_count(), s.body->triangles.data(), s.body->triangle_count());
  int i = 0;
  for (auto _ : state) rc->update_vertices(frames[i++ % 16].data());
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(kind == RaycasterKind::Embree ? (rigid ? "refit + rigid instances + commit" : "refit + commit")
                                               : "triangle edges (SoA)");
}
// Arg 1: the body's rigid parts declared (Embree: instances).
BENCHMARK_CAPTURE(BM_PartUpdate, embree, RaycasterKind::Embree)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PartUpdate, bruteforce, RaycasterKind::BruteForce)->Arg(0)->Unit(benchmark::kMicrosecond);

// The first frame of a worker: building the acceleration structure.
void BM_PartSetMesh(benchmark::State& state, RaycasterKind kind) {
  const Scene& s = scene();
  FrameState f;
  forward_kinematics(s.body->skeleton, s.motion, 0, f.pose);
  skin(*s.body, f.pose, f.ws);
  const bool rigid = state.range(0) == 1;
  for (auto _ : state) {
    auto rc = make_raycaster(kind);
    if (rigid) rc->set_rigid_parts(s.body->triangle_rigid_joint);
    rc->set_mesh(f.ws.vertices.data(), s.body->vertex_count(), s.body->triangles.data(), s.body->triangle_count());
    benchmark::DoNotOptimize(rc.get());
    state.counters["vertices_read"] = double(rc->vertices_read().empty() ? s.body->vertex_count()
                                                                         : int(rc->vertices_read().size()));
  }
  state.SetLabel(rigid ? "build, rigid parts as instances" : "build");
}
BENCHMARK_CAPTURE(BM_PartSetMesh, embree, RaycasterKind::Embree)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_PartRays(benchmark::State& state, RaycasterKind kind) {
  const Scene& s = scene();
  FrameState f;
  forward_kinematics(s.body->skeleton, s.motion, 300, f.pose);
  compute_skinning_matrices(*s.body, f.pose, f.ws);
  skin_vertices(*s.body, f.ws);
  skin_markers(s.markers, f.ws, f.markers);
  auto rc = make_raycaster(kind);
  const bool rigid = state.range(1) == 1;
  if (rigid) rc->set_rigid_parts(s.body->triangle_rigid_joint);
  rc->set_mesh(f.ws.vertices.data(), s.body->vertex_count(), s.body->triangles.data(), s.body->triangle_count());
  VisibilityOptions o;
  o.count_all_cameras = state.range(0) == 1;
  std::uint8_t vis[64], cnt[64];
  VisibilityStats stats;
  for (auto _ : state) compute_visibility(s.rig, *rc, f.markers.data(), int(f.markers.size()), o, vis, cnt, &stats);
  state.SetItemsProcessed(state.iterations());
  state.counters["rays/frame"] = double(stats.rays) / double(state.iterations());
  state.SetLabel(std::string(o.count_all_cameras ? "count_all_cameras" : "early exit") +
                 (rigid ? ", rigid parts as instances" : ""));
}
// Args: {count_all_cameras, rigid parts declared}.
BENCHMARK_CAPTURE(BM_PartRays, embree, RaycasterKind::Embree)
    ->Args({0, 0})->Args({1, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PartRays, bruteforce, RaycasterKind::BruteForce)->Args({0, 0})->Args({1, 0})->Unit(benchmark::kMicrosecond);

// The paper's eq. 4 taken literally: the closest hit over all triangles
// (nearest_hit), then t_closest < distance - epsilon; early exit over cameras.
void BM_PartRaysClosestHit(benchmark::State& state, RaycasterKind kind) {
  const Scene& s = scene();
  FrameState f;
  forward_kinematics(s.body->skeleton, s.motion, 300, f.pose);
  skin(*s.body, f.pose, f.ws);
  skin_markers(s.markers, f.ws, f.markers);
  auto rc = make_raycaster(kind);
  rc->set_mesh(f.ws.vertices.data(), s.body->vertex_count(), s.body->triangles.data(), s.body->triangle_count());
  const float eps = VisibilityOptions{}.epsilon;
  std::int64_t rays = 0;
  for (auto _ : state) {
    for (const auto& m : f.markers) {
      const Vec3f p = m.cast<float>();
      int seen = 0, c = 0;
      const int nc = s.rig.size();
      for (; c < nc && seen < 2 && seen + (nc - c) >= 2; ++c) {
        const CameraView& v = s.rig.views()[c];
        if (!v.sees(p)) continue;
        ++rays;
        const float d = (p - v.position).norm();
        seen += !(rc->nearest_hit(v.position, (p - v.position) / d, d).t < d - eps);
      }
      benchmark::DoNotOptimize(seen);
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["rays/frame"] = double(rays) / double(state.iterations());
  state.SetLabel("closest hit over all triangles (paper eq. 4), scalar loop; early exit over cameras");
}
BENCHMARK_CAPTURE(BM_PartRaysClosestHit, embree, RaycasterKind::Embree)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_PartRaysClosestHit, bruteforce, RaycasterKind::BruteForce)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
