#pragma once
// Corruption added on top of ray-traced visibility, as the OpenMoCap /
// MoCap-Solver training data has it (Holden 2018, "Robust solving of optical
// motion capture data by denoising", Sec. 4; MoCap-Solver's `corrupt`):
//
//  1. random occlusion: per frame alpha_o = min(|N(0, sigma_o)|, c * sigma_o)
//     (c = clip_sigmas = 2), then every marker is hidden with probability
//     alpha_o (Bernoulli), independently;
//  2. long gaps (off by default): per marker, a renewal process whose gap
//     lengths are drawn from a GapLengthDistribution, so that a random-
//     occlusion dataset can mimic real gap lengths (as LocalMoCap does);
//  3. shift noise: per frame alpha_s = min(|N(0, sigma_s)|, c * sigma_s), every
//     marker that is still visible is shifted with probability alpha_s by a
//     vector uniform in [-beta, beta] on each axis.
//
// A marker is visible in the output when it is visible in the input (ray
// tracing; all visible when no input mask is given) and not hidden by 1 or 2.
//
// Defaults (sigma_o = sigma_s = 0.1, c = 2, beta = 0.1 m) are the values of
// MoCap-Solver/Holden and reproduce the official OpenMoCap test data:
// E[alpha] = sigma * (sqrt(2/pi) * (1 - exp(-c^2/2)) + c * P(|Z| > c))
//          = 0.7809 * sigma = 7.81 % of the samples hidden and 7.81 % of the
// visible samples shifted (expected_clipped_half_normal_mean()). Measured on
// the official 78_78_33_poses_0.npz (M1 against M): 8.24 % of the visible
// samples shifted, by at most 0.0999 m per axis, the offsets uniform; the
// median marker is occluded in 7.9 % of the frames (random part); the total
// 11.6 % includes a few markers hidden 26-38 % of the time, which is the
// structured (ray-traced) occlusion that random occlusion does not model.
// See docs/FORMATS.md "## Occlusion statistics".
//
// Determinism: one seed gives the same output on every platform. The
// generator is std::mt19937_64 (fully specified by the standard); uniforms
// are (x >> 11) * 2^-53 and normals Box-Muller, written here rather than with
// std::*_distribution, whose algorithms differ between standard libraries.
// Random occlusion and shift use the stream seeded with `seed`; gap k uses a
// stream seeded with splitmix64(seed ^ (k + 1) * golden), so turning gaps on
// does not change the random occlusion and shift draws. Per frame the main
// stream draws alpha_o, alpha_s, then per marker 5 uniforms (occlusion,
// shift, dx, dy, dz) whatever the input mask is.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "openmocap/core/random.hpp"  // uniform01, standard_normal, splitmix64

namespace omc {

/// A discrete distribution of gap lengths in frames (length -> weight).
class GapLengthDistribution {
 public:
  GapLengthDistribution() = default;
  /// From (length, weight) pairs; lengths >= 1, weights >= 0, not all 0.
  /// Throws omc::Error otherwise.
  explicit GapLengthDistribution(const std::map<int, double>& weights);
  /// From exact per-length counts (e.g. OcclusionStats::gap_lengths).
  static GapLengthDistribution from_counts(const std::map<int, std::int64_t>& counts);
  /// Geometric on {1, 2, ...} with the given mean (>= 1), truncated at
  /// max_length (the rest of the mass moves to max_length).
  static GapLengthDistribution geometric(double mean, int max_length = 2000);

  bool empty() const { return lengths_.empty(); }
  double mean() const;
  int max_length() const { return lengths_.empty() ? 0 : lengths_.back(); }
  /// One length from the generator (inverse CDF on one uniform).
  int sample(std::mt19937_64& rng) const;
  const std::vector<int>& lengths() const { return lengths_; }
  const std::vector<double>& probabilities() const { return probs_; }

 private:
  std::vector<int> lengths_;   ///< ascending
  std::vector<double> probs_;  ///< normalised
  std::vector<double> cdf_;
};

struct CorruptionOptions {
  /// Random occlusion: sigma of the per-frame occlusion probability
  /// (0 disables). Default 0.1 -> 7.81 % expected.
  double occlusion_sigma = 0.1;
  /// Shift noise: sigma of the per-frame shift probability (0 disables).
  double shift_sigma = 0.1;
  /// Both per-frame probabilities are min(|N(0, sigma)|, clip_sigmas * sigma).
  double clip_sigmas = 2.0;
  /// Shift offsets are uniform in [-shift_beta_m, shift_beta_m] per axis.
  double shift_beta_m = 0.1;
  /// Long gaps: expected fraction of a marker's frames inside long gaps
  /// (0 disables; must be < 1). A gap starts in a visible frame with
  /// probability p = f / (mean * (1 - f)), so that the long-run hidden
  /// fraction of the renewal process is f.
  double gap_fraction = 0.0;
  /// Gap lengths for the long gaps; must be non-empty when gap_fraction > 0.
  GapLengthDistribution gap_lengths;
  /// Seed of all random draws (see the header comment).
  std::uint64_t seed = 0;
};

/// Per-sample flags and the positions the solver sees (F*K, frame-major).
struct CorruptionResult {
  int frames = 0, markers = 0;
  std::vector<Eigen::Vector3f> positions;  ///< clean + shift; (0,0,0) where hidden
  std::vector<std::uint8_t> visible;       ///< 1 observed
  std::vector<std::uint8_t> random_occluded;  ///< hidden by random occlusion (1)
  std::vector<std::uint8_t> gap_occluded;     ///< hidden by a long gap (2)
  std::vector<std::uint8_t> shifted;          ///< visible and shifted (3)
  /// Fractions of all samples: hidden in the output, and shifted among the
  /// visible ones.
  double hidden_fraction() const;
  double shifted_fraction_of_visible() const;
};

/// E[min(|Z| sigma, clip * sigma)] for Z ~ N(0, 1): the expected per-frame
/// probability, i.e. the expected hidden (or shifted) fraction.
double expected_clipped_half_normal_mean(double sigma, double clip_sigmas = 2.0);

/// Corrupts F*K clean positions. `visible_in` (F*K, may be null = all
/// visible) is the ray-traced mask. Throws omc::Error for bad options.
CorruptionResult corrupt_markers(int frames, int markers, const Eigen::Vector3f* clean,
                                 const std::uint8_t* visible_in, const CorruptionOptions& options);

}  // namespace omc
