#pragma once
// Camera layout search (`openmocap layouts`, the paper's choice of rigs by
// KL divergence against SFU): N random rigs (CameraRig::random, seeds
// derived from one seed) are scored on the same motions and body by
// KL(ray-traced statistics || reference), lowest first. Each frame is
// skinned once and its BVH refitted once; then every candidate's cameras
// cast their rays on it, so the cost grows with rays, not with skinning.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/capture/camera_rig.hpp"
#include "openmocap/capture/occlusion_stats.hpp"
#include "openmocap/capture/raycaster.hpp"
#include "openmocap/capture/visibility.hpp"
#include "openmocap/skeleton/motion.hpp"

namespace omc {

struct RigSearchOptions {
  int candidates = 32;
  std::uint64_t seed = 0;  ///< candidate c uses CameraRig::random(random, splitmix64(seed + c))
  RandomRigOptions random;
  VisibilityOptions visibility;  ///< early exit (only the verdict matters)
  RaycasterKind raycaster = embree_available() ? RaycasterKind::Embree : RaycasterKind::BruteForce;
  KlOptions kl;
  int block_frames = 64;  ///< frames per parallel work item
};

struct RigCandidate {
  int index = 0;
  std::uint64_t seed = 0;
  CameraRig rig;
  OcclusionStats stats;  ///< ray-traced statistics over all motions
  KlResult kl;
};

/// Scores the candidates; `motions` are motions of body.skeleton
/// (retarget_onto_body). Returns all candidates sorted by kl.combined
/// (ties: lower index first). `progress` (may be empty) gets frames done.
std::vector<RigCandidate> score_random_rigs(const BodyInstance& body, const std::vector<AttachedMarker>& markers,
                                            const std::vector<Motion>& motions, const OcclusionStats& reference,
                                            const RigSearchOptions& options,
                                            const std::function<void(std::int64_t)>& progress = {});

}  // namespace omc
