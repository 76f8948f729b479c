#pragma once
// Derived test and training sets with another occlusion model, for the
// paper's dataset analysis (Table 3: train on random-only vs ray-traced +
// random occlusion, test on real occlusion). A shard keeps its clean
// markers M, joints and rotations; its observed markers M1, `visible`,
// `ray_occluded` and `shifted` are drawn again:
//   - RandomOnly: random occlusion and shift noise (capture/corruption.hpp)
//     on the clean markers with no ray tracing at all (the paper's
//     "random occlusion" training data); ray_occluded = 0.
//   - RealGaps: the gap mask of a real take, one of several picked per
//     shard (labels mapped onto the dataset's marker names; markers the
//     take lacks stay visible; gap-filled C3D samples count as gaps),
//     resampled to the shard's rate and started at a per-shard random
//     time (cyclic), then shift noise on the visible markers and no random
//     occlusion unless asked; ray_occluded = the real gaps (they stand in
//     for structured occlusion).
// Every draw is seeded from (seed, shard file name): the same command gives
// the same dataset. See docs/FORMATS.md "## Remasked datasets".
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/capture/corruption.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/dataset/shard.hpp"

namespace omc {

/// A real take's occlusion: which of the dataset's markers were seen in each
/// of its frames.
struct RealGapMask {
  std::string source;               ///< the take's path
  double fps = 0.0;
  int frames = 0;
  std::vector<std::string> markers; ///< K, the dataset's marker names
  std::vector<std::uint8_t> visible;  ///< frames * K
  std::vector<std::string> missing;   ///< dataset markers the take lacks (kept visible)
  double occluded_fraction() const;
};

/// Reads a C3D, TRC or SFU take and maps its labels onto `markers`
/// (markers/label_map.hpp: subject prefixes, aliases). A C3D sample with
/// residual 0 was gap-filled by the capture software: it counts as a gap
/// when `filled_are_gaps` (the marker was not seen). Throws omc::Error
/// naming the file when it cannot be read, has no frame, or shares fewer
/// than half of the markers.
RealGapMask read_real_gap_mask(const std::filesystem::path& take, const std::vector<std::string>& markers,
                               bool filled_are_gaps = true);

struct RemaskOptions {
  enum class Mode { RandomOnly, RealGaps };
  Mode mode = Mode::RandomOnly;
  /// Random occlusion and shift noise. RandomOnly: both as given (default:
  /// the source dataset's settings.corruption, see remask_dataset).
  /// RealGaps: occlusion_sigma is usually 0 (the real gaps only).
  CorruptionOptions corruption;
  /// RealGaps: one or more takes' masks (same markers); each shard uses
  /// one, picked at random (seeded per shard).
  std::vector<const RealGapMask*> gaps;
  std::uint64_t seed = 1;
  /// Splits to rewrite; the others are left out of the derived dataset.
  std::vector<std::string> splits = {"train", "val", "test"};
  bool progress = true;
};

const char* remask_mode_name(RemaskOptions::Mode mode);

/// One shard with new occlusion (`name` seeds the draws and names errors).
Shard remask_shard(const Shard& shard, const RemaskOptions& options, const std::string& name);

/// Every shard of `options.splits` of the dataset at `in`, written to `out`
/// (shards + manifest.json: the source manifest with only those entries,
/// settings.remask describing the derivation and settings.corruption the
/// options used). Refuses out == in. Returns a summary (shards, frames,
/// occluded fraction before and after).
Json remask_dataset(const std::filesystem::path& in, const std::filesystem::path& out, const RemaskOptions& options);

/// The source dataset's settings.corruption (manifest) as options, the
/// defaults where a key is absent.
CorruptionOptions corruption_from_manifest(const Json& manifest);

}  // namespace omc
