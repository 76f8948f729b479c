#pragma once
// Occlusion statistics of a dataset or of real takes (paper Fig. 3 and 5):
// per-marker occlusion probability and the gap-length distribution, and the
// KL divergence between two such statistics (the score the paper's rig
// search minimises against SFU). JSON layout and definitions: docs/FORMATS.md
// "## Occlusion statistics".
//
// A gap is a maximal run of consecutive missing frames of one marker; runs
// touching the first or last frame of a take count too. A visible sample with
// residual 0 (gap-filled by the capture software, e.g. 1160 samples of CMU
// 01_01) is visible, not a gap; it is counted in `gap_filled_samples`.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/io/marker_sequence.hpp"

namespace omc {

/// Gap-length buckets of the histogram, as in real-gaps/totals.tsv: 1, 2-5,
/// 6-10, 11-30, 31-120, >120 frames. Lower bounds; the last bucket is open.
inline const std::vector<int> kDefaultGapBinLowerBounds = {1, 2, 6, 11, 31, 121};

struct MarkerOcclusion {
  std::string name;
  std::int64_t frames = 0;          ///< frames of the takes that have this marker
  std::int64_t missing_frames = 0;
  std::int64_t gap_count = 0;
  std::int64_t max_gap_frames = 0;
  double occlusion_probability() const { return frames ? double(missing_frames) / double(frames) : 0.0; }
  double mean_gap_frames() const { return gap_count ? double(missing_frames) / double(gap_count) : 0.0; }
};

struct OcclusionStats {
  std::vector<MarkerOcclusion> markers;        ///< in first-seen order
  std::map<int, std::int64_t> gap_lengths;     ///< exact length (frames) -> gap count, all markers
  std::int64_t frames = 0;                     ///< sum of the frames of all takes
  std::int64_t takes = 0;
  std::int64_t gap_filled_samples = 0;         ///< visible with residual exactly 0
  std::vector<std::string> sources;            ///< input files (for the JSON)

  std::vector<std::string> marker_names() const;
  std::vector<double> occlusion_probability() const;
  std::int64_t samples() const;          ///< sum over markers of frames
  std::int64_t missing_samples() const;
  double missing_fraction() const;
  std::int64_t gap_count() const;
  double mean_gap_frames() const;        ///< missing samples / gaps (0 when none)
  /// Gap counts per bucket of `lower_bounds` (ascending, first >= 1; gaps
  /// shorter than the first bound are not counted).
  std::vector<std::int64_t> binned_gaps(const std::vector<int>& lower_bounds = kDefaultGapBinLowerBounds) const;
  const MarkerOcclusion* find(const std::string& name) const;
};

/// Statistics of one take: `visible` is F*K, frame-major, 1 = observed.
OcclusionStats compute_stats(const std::vector<std::string>& marker_names, int frames,
                             const std::uint8_t* visible);
/// The same for a MarkerSequence; also counts residual-0 (gap-filled) samples.
OcclusionStats compute_stats(const MarkerSequence& seq);

/// Adds `b` into `a`: markers matched by exact name (new names appended),
/// frames, missing frames, gaps and gap lengths summed, maximum gap max'ed.
void merge(OcclusionStats& a, const OcclusionStats& b);
OcclusionStats merged(const std::vector<OcclusionStats>& all);

/// JSON with keys markers, occlusion_probability, missing_frames,
/// marker_frames, gap_count, max_gap_frames (per marker), gap_histogram
/// ({bins: [{label, min, max (null = open), count}], lengths: {"1": n, ...}}),
/// frames, takes, samples, missing_samples, missing_fraction, mean_gap_frames,
/// total_gaps, gap_filled_samples, sources.
Json to_json(const OcclusionStats& stats);
/// Reads what to_json writes; throws omc::Error naming `file` for a bad key.
OcclusionStats from_json(const Json& j, const std::string& file = "<json>");

/// The inputs `openmocap stats` accepts: .c3d, SFU .txt, .npz shards, and
/// folders of those (recursive, sorted). Throws omc::Error for a missing
/// path, an unsupported file or a folder with no input in it.
std::vector<std::filesystem::path> collect_stats_inputs(const std::vector<std::filesystem::path>& inputs);
/// Statistics of one file: C3D (read_c3d_markers), SFU text
/// (read_sfu_text), npz shard (key `visible` when present, else M1 == (0,0,0)
/// is missing; names from `marker_names`, else "m0", "m1", ...).
OcclusionStats stats_from_file(const std::filesystem::path& path);

/// Options of kl_divergence (definitions in docs/FORMATS.md).
struct KlOptions {
  /// Additive (Laplace) smoothing added to every normalised probability
  /// before renormalising: P~(i) = (P(i) + epsilon) / (1 + n epsilon).
  double epsilon = 1e-3;
  /// Gap-length bins (lower bounds, the last open), fixed for P and Q.
  std::vector<int> gap_bins = kDefaultGapBinLowerBounds;
  /// Match marker names after dropping a "Subject:" prefix, case-insensitively.
  bool strip_subject_prefix = true;
  /// combined = marker_weight * KL_markers + gap_weight * KL_gaps.
  double marker_weight = 0.5;
  double gap_weight = 0.5;
};

struct KlResult {
  double markers = 0.0;   ///< KL(P||Q) of the per-marker occlusion distributions (nats)
  double gaps = 0.0;      ///< KL(P||Q) of the binned gap-length distributions (nats)
  double combined = 0.0;  ///< weighted sum
  int matched_markers = 0;
  std::vector<std::string> unmatched_p, unmatched_q;  ///< names only in P / only in Q
};

/// KL(P||Q) = sum_i P~(i) log(P~(i) / Q~(i)) on (a) the per-marker occlusion
/// probabilities of the markers present in both, normalised to sum 1 over
/// those markers (uniform when all are 0), and (b) the gap counts in
/// `gap_bins`, normalised (uniform when there are no gaps); both smoothed as
/// in KlOptions. Finite for any input; 0 iff the smoothed distributions agree.
/// Throws omc::Error when no marker name matches.
KlResult kl_divergence(const OcclusionStats& p, const OcclusionStats& q, const KlOptions& options = {});

/// Marker name used for matching: "Subject0005:LFHD" -> "LFHD" (upper case).
std::string canonical_marker_name(const std::string& name, bool strip_subject_prefix = true);

}  // namespace omc
