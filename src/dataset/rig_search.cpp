#include "openmocap/dataset/rig_search.hpp"

#include <fmt/format.h>
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <memory>

#include "openmocap/body/skinning.hpp"
#include "openmocap/capture/corruption.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/parallel.hpp"
#include "openmocap/skeleton/kinematics.hpp"

namespace omc {

std::vector<RigCandidate> score_random_rigs(const BodyInstance& body, const std::vector<AttachedMarker>& markers,
                                            const std::vector<Motion>& motions, const OcclusionStats& reference,
                                            const RigSearchOptions& o,
                                            const std::function<void(std::int64_t)>& progress) {
  if (o.candidates < 1) throw Error("layouts: --candidates must be at least 1");
  if (motions.empty()) throw Error("layouts: no motion");
  const int N = o.candidates, K = static_cast<int>(markers.size());
  std::vector<RigCandidate> cands(static_cast<size_t>(N));
  for (int c = 0; c < N; ++c) {
    cands[c].index = c;
    cands[c].seed = splitmix64(o.seed + static_cast<std::uint64_t>(c));
    CameraRig r = CameraRig::random(o.random, cands[c].seed);
    cands[c].rig = CameraRig(r.cameras(), fmt::format("random{:03d}", c), r.volume());
  }
  std::vector<std::string> names;
  for (const auto& m : markers) names.push_back(m.name);

  struct Worker {
    std::unique_ptr<Raycaster> raycaster;
    SkinWorkspace ws;
    Pose pose;
    std::vector<Vec3> marker_pos;
  };
  tbb::enumerable_thread_specific<Worker> workers;
  for (const Motion& motion : motions) {
    if (motion.joints != body.joint_count()) throw Error("layouts: motion not retargeted onto the body");
    const int F = motion.frames;
    // visible[c][f*K + k]
    std::vector<std::vector<std::uint8_t>> vis(static_cast<size_t>(N), std::vector<std::uint8_t>(size_t(F) * K, 0));
    parallel_for_blocks(F, std::max(1, o.block_frames), [&](std::int64_t f0, std::int64_t f1) {
      Worker& w = workers.local();
      // One body: a worker's mesh keeps its topology, so later blocks refit.
      bool fresh = !w.raycaster;
      if (fresh) w.raycaster = make_raycaster(o.raycaster);
      for (std::int64_t f = f0; f < f1; ++f) {
        forward_kinematics(body.skeleton, motion, static_cast<int>(f), w.pose);
        compute_skinning_matrices(body, w.pose, w.ws);
        skin_markers(markers, w.ws, w.marker_pos);
        track_body_mesh(*w.raycaster, body, w.ws, fresh);
        fresh = false;
        for (int c = 0; c < N; ++c)
          compute_visibility(cands[c].rig, *w.raycaster, w.marker_pos.data(), K, o.visibility,
                             &vis[c][size_t(f) * K], nullptr);
      }
      if (progress) progress(f1 - f0);
    });
    for (int c = 0; c < N; ++c) merge(cands[c].stats, compute_stats(names, F, vis[c].data()));
  }
  for (auto& c : cands) c.kl = kl_divergence(c.stats, reference, o.kl);
  std::stable_sort(cands.begin(), cands.end(), [](const RigCandidate& a, const RigCandidate& b) {
    return a.kl.combined < b.kl.combined;
  });
  return cands;
}

}  // namespace omc
