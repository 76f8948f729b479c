#pragma once
// Hybrid solver (issue 5 item 6, beyond the paper): the network's solution
// (SolverModel: joints, world rotations, filled markers; e.g. models/default)
// is the initial guess and the occlusion fill of the Ceres IK on a calibrated
// subject (ik_solver.hpp). The result has the subject's constant bone
// lengths and fits the visible markers as the IK does.
//
// Per frame, in time order:
//   - guess: local rotations from the network's world rotations (the
//     model's parents), root at the network's root joint; it seeds LM and is
//     the fallback of held segments (network_init; else the IK alone: the
//     previous frame);
//   - markers: every observed marker (weight 1) and, for an occluded one,
//     the network's filled marker with weight fill_weight (0: none), so a
//     segment with fewer than min_segment_markers observed markers is still
//     solved when the fill completes it. With fill_thin_segments_only (the
//     default) an occluded marker is filled only when a joint of its chain
//     has too few observed markers: where the observations determine the
//     pose, the network's marker error (centimetres) would only pull it off;
//   - a frame where the network has no usable marker (nothing visible) has
//     no guess: the previous frame's pose is repeated (counted).
// No NaN ever comes out: the IK's own fallbacks (ik_solver.hpp) apply.
#include <cstdint>
#include <span>
#include <vector>

#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/solver/solver_model.hpp"

namespace omc {

struct HybridOptions {
  IkOptions ik;               ///< the IK baseline's defaults
  bool network_init = true;   ///< start LM at (and fall back to) the network's pose
  /// Weight of a network-filled (occluded) marker's residual against an
  /// observed one's 1. 0.3: the filled markers of models/default are off by
  /// about 3.5 cm on the test split (occluded-marker error), several times
  /// the observed markers' few mm, so they steer the segments the
  /// observations cannot pin down without pulling the well-seen ones.
  double fill_weight = 0.3;
  /// Fill only the markers of segments the observations leave undetermined
  /// (see the file comment); false: every occluded marker.
  bool fill_thin_segments_only = true;
};

/// What happened, summed over the frames.
struct HybridCounters {
  int frames = 0;
  int network_invalid_frames = 0;       ///< no usable marker for the network: no guess, previous frame
  int repeated_frames = 0;              ///< no marker at all for the IK: pose repeated
  int flagged_frames = 0;               ///< IK flags (held segments, repeated frames)
  std::int64_t filled_markers = 0;      ///< occluded samples given the network's marker
  /// (frame, joint) segments with fewer than min_segment_markers observed
  /// markers that the fill made solvable.
  std::int64_t segments_completed_by_fill = 0;
  std::int64_t held_segments = 0;       ///< (frame, joint) held at the fallback (network or previous frame)
  double network_seconds = 0, ik_seconds = 0;
  Json to_json() const;
};

struct HybridResult {
  IkSolution ik;                           ///< poses, joints, world rotations, FK markers of every frame
  std::vector<SolverModel::Output> network;  ///< the network's own output per frame
  HybridCounters counters;
};

/// `positions`, `visible`: frames * K in the model's marker order (NaN or
/// visible 0 = missing). The subject's markers and joints must be the
/// model's (same names, same order): omc::Error otherwise, and for size
/// mismatches.
HybridResult solve_hybrid(const SubjectModel& subject, const SolverModel& model, int frames,
                          std::span<const Vec3f> positions, std::span<const std::uint8_t> visible,
                          const HybridOptions& options = {});
/// The same from network outputs already computed (one per frame, the
/// subject's joint and marker order; any per-frame solver's, e.g. a learned
/// baseline's): their world rotations become local ones with the subject's
/// parents.
HybridResult solve_hybrid(const SubjectModel& subject, std::vector<SolverModel::Output> network, int frames,
                          std::span<const Vec3f> positions, std::span<const std::uint8_t> visible,
                          const HybridOptions& options = {});

}  // namespace omc
