#include "openmocap/capture/visibility.hpp"

#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>

#include "openmocap/body/skinning.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/parallel.hpp"
#include "openmocap/skeleton/kinematics.hpp"

namespace omc {
namespace {

template <class P>
void visibility_impl(const CameraRig& rig, const Raycaster& raycaster, const P* markers, int n_markers,
                     const VisibilityOptions& o, std::uint8_t* visible, std::uint8_t* counts, VisibilityStats* stats) {
  if (o.min_cameras < 0) throw Error("visibility: min_cameras must be >= 0");
  const auto& views = rig.views();
  const int nc = static_cast<int>(views.size());
  VisibilityStats s;
  s.markers = n_markers;
  for (int k = 0; k < n_markers; ++k) {
    const Vec3f m = markers[k].template cast<float>();
    int seen = 0;
    for (int c = 0; c < nc; ++c) {
      if (!o.count_all_cameras) {
        if (seen >= o.min_cameras) break;                // verdict: visible
        if (seen + (nc - c) < o.min_cameras) break;      // verdict: hidden
      }
      ++s.frustum_tests;
      const CameraView& v = views[c];
      if (!v.sees(m)) continue;
      ++s.rays;
      if (raycaster.occluded(v.position, m, o.epsilon)) {
        ++s.occluded_rays;
        continue;
      }
      ++seen;
    }
    visible[k] = seen >= o.min_cameras ? 1 : 0;
    if (counts) counts[k] = static_cast<std::uint8_t>(std::min(seen, 255));
  }
  if (stats) stats->add(s);
}

}  // namespace

void compute_visibility(const CameraRig& rig, const Raycaster& raycaster, const Vec3* markers, int n_markers,
                        const VisibilityOptions& options, std::uint8_t* visible, std::uint8_t* camera_counts,
                        VisibilityStats* stats) {
  visibility_impl(rig, raycaster, markers, n_markers, options, visible, camera_counts, stats);
}

void compute_visibility(const CameraRig& rig, const Raycaster& raycaster, const Vec3f* markers, int n_markers,
                        const VisibilityOptions& options, std::uint8_t* visible, std::uint8_t* camera_counts,
                        VisibilityStats* stats) {
  visibility_impl(rig, raycaster, markers, n_markers, options, visible, camera_counts, stats);
}

void set_body_mesh(Raycaster& raycaster, const BodyInstance& body, const SkinWorkspace& ws) {
  if (ws.vertices.size() != size_t(body.vertex_count()))
    throw Error("ray caster: " + std::to_string(ws.vertices.size()) + " skinned vertices for a body of " +
                std::to_string(body.vertex_count()));
  raycaster.set_rigid_parts(body.triangle_rigid_joint);
  raycaster.set_mesh(ws.vertices.data(), body.vertex_count(), body.triangles.data(), body.triangle_count());
}

void track_body_mesh(Raycaster& raycaster, const BodyInstance& body, SkinWorkspace& ws, bool first_frame) {
  if (first_frame || raycaster.vertex_count() != body.vertex_count()) {
    skin_vertices(body, ws);
    set_body_mesh(raycaster, body, ws);
    return;
  }
  if (raycaster.vertices_read().empty())
    skin_vertices(body, ws);
  else
    skin_vertex_subset(body, ws, raycaster.vertices_read());
  raycaster.update_vertices(ws.vertices.data());
}

std::uint8_t camera_marker_state(const CameraView& view, const Raycaster& raycaster, const Vec3f& marker,
                                 float epsilon) {
  if (!view.sees(marker)) return 0;
  return raycaster.occluded(view.position, marker, epsilon) ? 2 : 1;
}

SequenceVisibility compute_sequence_visibility(const BodyInstance& body, const std::vector<AttachedMarker>& markers,
                                               const Motion& motion, const CameraRig& rig,
                                               const SequenceVisibilityOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (motion.joints != body.joint_count())
    throw Error("capture: the motion has " + std::to_string(motion.joints) + " joints, the body's skeleton " +
                std::to_string(body.joint_count()) + " (retarget the motion onto the body first)");
  const int F = motion.frames, K = static_cast<int>(markers.size());
  SequenceVisibility out;
  out.frames = F;
  out.markers = K;
  out.visible.assign(size_t(F) * K, 0);
  out.camera_counts.assign(size_t(F) * K, 0);
  if (options.keep_markers) out.positions.assign(size_t(F) * K, Vec3f::Zero());

  struct Worker {
    std::unique_ptr<Raycaster> raycaster;
    SkinWorkspace ws;
    Pose pose;
    std::vector<Vec3> marker_pos;
    VisibilityStats stats;
  };
  tbb::enumerable_thread_specific<Worker> workers;
  auto run_block = [&](std::int64_t begin, std::int64_t end) {
    Worker& w = workers.local();
    for (std::int64_t f = begin; f < end; ++f) {
      forward_kinematics(body.skeleton, motion, static_cast<int>(f), w.pose);
      compute_skinning_matrices(body, w.pose, w.ws);
      skin_markers(markers, w.ws, w.marker_pos);
      const bool first = !w.raycaster;
      if (first) w.raycaster = make_raycaster(options.raycaster);
      track_body_mesh(*w.raycaster, body, w.ws, first);
      const size_t row = size_t(f) * K;
      compute_visibility(rig, *w.raycaster, w.marker_pos.data(), K, options.visibility, &out.visible[row],
                         &out.camera_counts[row], &w.stats);
      if (options.keep_markers)
        for (int k = 0; k < K; ++k) out.positions[row + k] = w.marker_pos[k].cast<float>();
    }
  };
  if (options.serial)
    run_block(0, F);
  else
    parallel_for_blocks(F, std::max(1, options.block_frames), run_block);
  for (const Worker& w : workers) out.stats.add(w.stats);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace omc
