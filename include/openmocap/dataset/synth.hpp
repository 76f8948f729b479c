#pragma once
// The CMU-Occlu generator (`openmocap synth`): motions drive bodies of
// several shapes, markers sit on the skin, the camera rig ray-traces which
// markers it sees, corruption is added on top, and one shard is written per
// motion x body (x layout x rig). Per shard:
//   read_motion -> first `max_frames` capture frames -> NaN check ->
//   retarget onto the body (feet grounded) -> pose jitter (train split,
//   optional) -> per frame: FK, skinning,
//   marker skinning, ray caster refit, visibility -> corrupt_markers
//   (random occlusion, optional long gaps, shift) -> write_shard.
// Work is parallel over motions (each motion's shards in one task), with one
// ray caster, skin workspace and pose per thread, never inside a frame.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "openmocap/body/body.hpp"
#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/capture/corruption.hpp"
#include "openmocap/capture/occlusion_stats.hpp"
#include "openmocap/capture/raycaster.hpp"
#include "openmocap/capture/visibility.hpp"
#include "openmocap/dataset/manifest.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/skeleton/pose_jitter.hpp"
#include "openmocap/skeleton/retarget.hpp"

namespace omc {

/// BVH and AMC files among `inputs` (files as given; folders searched
/// recursively, sorted; `.asf` skipped, since an AMC finds its own).
/// Throws omc::Error for a missing path, an unsupported file, or no motion.
std::vector<std::filesystem::path> collect_motion_files(const std::vector<std::filesystem::path>& inputs);

/// read_motion, then the capture frames [reference_frames,
/// reference_frames + max_frames) (max_frames <= 0: all). Throws omc::Error
/// naming the file and frame when a rotation or root position is not finite,
/// and when no frame is left.
MotionFile read_capture_motion(const std::filesystem::path& file, int max_frames, int* first_frame = nullptr);

/// Retargets onto `body` with the feet grounded (target_rest_root_height =
/// body.rest_joints[0].z()).
Motion retarget_onto_body(const MotionFile& motion, const BodyInstance& body, RetargetSummary* summary = nullptr);

struct SynthOptions {
  std::vector<std::filesystem::path> motions;  ///< files or folders
  std::filesystem::path out;
  BodyKind body = BodyKind::MakeHuman;
  std::filesystem::path assets;   ///< MakeHuman folder (empty: default_makehuman_dir())
  std::string layout = "cmu41";   ///< MarkerLayout::builtin name or path
  /// CameraRig::preset name or path. Default sparse4: like the paper's four
  /// KL-chosen cameras it occludes like a real capture; ring12 hides almost
  /// nothing on a walk (docs/RESULTS.md).
  std::string rig = "sparse4";
  RaycasterKind raycaster = embree_available() ? RaycasterKind::Embree : RaycasterKind::BruteForce;
  int shapes = 1;                 ///< bodies per split pool = bodies per motion
  std::uint64_t seed = 0;
  int max_frames = 0;             ///< per take, 0 = all
  int shard_index = 0, shard_count = 1;  ///< --shard i/N
  SplitOptions splits;
  /// Marker placement jitter (m, tangential): one marker configuration per
  /// body, seeded by (seed, body id).
  double jitter_m = 0.005;
  /// New poses for the train split (skeleton/pose_jitter.hpp); off by
  /// default. Val and test shards keep the captured motion, so that their
  /// scores stay comparable with data made without it. `seed` is replaced
  /// per shard by stable_hash("pose/" + shard file, seed).
  PoseJitterOptions pose_jitter;
  /// Corruption on top of the rays; `seed` is replaced per shard by
  /// stable_hash(shard file, seed).
  CorruptionOptions corruption;
  /// Exact camera counts by default (the `cameras` key).
  VisibilityOptions visibility = [] {
    VisibilityOptions v;
    v.count_all_cameras = true;
    return v;
  }();
  bool compress = true;
  /// When given, KL(ray || ref), KL(final || ref), KL(random-only || ref).
  std::optional<OcclusionStats> reference;
  bool progress = true;
  /// Warnings (rig validation, ...); default prints to stderr.
  std::function<void(const std::string&)> warn;
};

struct ShardOutcome {
  int index = 0;              ///< manifest index
  std::string file, motion, take, body, split;
  int frames = 0;
  OcclusionStats ray;         ///< ray tracing only (ray_occluded)
  OcclusionStats final_mask;  ///< `visible`: rays + random occlusion (+ gaps)
  OcclusionStats random_only; ///< the same corruption with every ray visible
  double root_scale = 1, ground_shift = 0;
};

struct SynthSummary {
  int shards = 0;
  std::int64_t frames = 0;
  double seconds = 0;
  OcclusionStats ray, final_mask, random_only;
  std::vector<ShardOutcome> outcomes;  ///< manifest order
  std::optional<KlResult> kl_ray, kl_final, kl_random_only;
  double frames_per_second() const { return seconds > 0 ? double(frames) / seconds : 0.0; }
  /// Keys: frames, occluded_fraction, mean_gap_frames (of `visible`),
  /// seconds, frames_per_second, shards, ray_* and random_only_* of the same,
  /// gap buckets, kl (when a reference was given), per_shard, per_take (ray
  /// statistics per take: to_json of OcclusionStats).
  Json to_json() const;
  /// A few lines for the terminal.
  std::string text() const;
};

/// Plans the dataset, writes manifest.json (identical for every i of N),
/// this process's shards and summary-<i>-of-<N>.json. Throws omc::Error on
/// bad input (naming motion, frame, layout landmark ...).
SynthSummary run_synth(const SynthOptions& options);

/// The settings stored in manifest.json and in every shard's meta.
Json synth_settings_json(const SynthOptions& options);

}  // namespace omc
