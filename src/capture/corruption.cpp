#include "openmocap/capture/corruption.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc {

double expected_clipped_half_normal_mean(double sigma, double c) {
  // E[min(|Z|, c)] = sqrt(2/pi) (1 - exp(-c^2/2)) + c P(|Z| > c).
  const double tail = std::erfc(c / std::sqrt(2.0));
  return sigma * (std::sqrt(2.0 / M_PI) * (1.0 - std::exp(-0.5 * c * c)) + c * tail);
}

// --- GapLengthDistribution -------------------------------------------------

GapLengthDistribution::GapLengthDistribution(const std::map<int, double>& weights) {
  double total = 0;
  for (auto [len, w] : weights) {
    if (len < 1) throw Error(fmt::format("gap length distribution: length {} < 1", len));
    if (!(w >= 0) || !std::isfinite(w)) throw Error(fmt::format("gap length distribution: bad weight for length {}", len));
    total += w;
  }
  if (!(total > 0)) throw Error("gap length distribution: all weights are 0");
  double acc = 0;
  for (auto [len, w] : weights) {
    if (w == 0) continue;
    lengths_.push_back(len);
    probs_.push_back(w / total);
    acc += w / total;
    cdf_.push_back(acc);
  }
  cdf_.back() = 1.0;
}

GapLengthDistribution GapLengthDistribution::from_counts(const std::map<int, std::int64_t>& counts) {
  std::map<int, double> w;
  for (auto [len, n] : counts) w[len] = static_cast<double>(n);
  return GapLengthDistribution(w);
}

GapLengthDistribution GapLengthDistribution::geometric(double mean, int max_length) {
  if (!(mean >= 1.0) || max_length < 1) throw Error("geometric gap lengths: mean must be >= 1 and max_length >= 1");
  const double p = 1.0 / mean;  // P(L = l) = p (1-p)^(l-1)
  std::map<int, double> w;
  double rest = 1.0;
  for (int l = 1; l < max_length; ++l) {
    double pl = p * std::pow(1.0 - p, l - 1);
    w[l] = pl;
    rest -= pl;
  }
  w[max_length] = std::max(0.0, rest);
  return GapLengthDistribution(w);
}

double GapLengthDistribution::mean() const {
  double m = 0;
  for (size_t i = 0; i < lengths_.size(); ++i) m += lengths_[i] * probs_[i];
  return m;
}

int GapLengthDistribution::sample(std::mt19937_64& rng) const {
  if (lengths_.empty()) throw Error("gap length distribution is empty");
  const double u = uniform01(rng);
  auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
  if (it == cdf_.end()) --it;
  return lengths_[static_cast<size_t>(it - cdf_.begin())];
}

// --- corruption --------------------------------------------------------------

double CorruptionResult::hidden_fraction() const {
  if (visible.empty()) return 0.0;
  size_t hidden = std::count(visible.begin(), visible.end(), std::uint8_t{0});
  return static_cast<double>(hidden) / visible.size();
}

double CorruptionResult::shifted_fraction_of_visible() const {
  size_t vis = 0, sh = 0;
  for (size_t i = 0; i < visible.size(); ++i) vis += visible[i] != 0, sh += shifted[i] != 0;
  return vis ? static_cast<double>(sh) / vis : 0.0;
}

namespace {

double clipped_alpha(std::mt19937_64& rng, double sigma, double clip) {
  const double z = standard_normal(rng);  // always drawn: keeps the stream aligned
  if (sigma <= 0) return 0.0;
  return std::min(std::fabs(z) * sigma, clip * sigma);
}

}  // namespace

CorruptionResult corrupt_markers(int frames, int markers, const Eigen::Vector3f* clean,
                                 const std::uint8_t* visible_in, const CorruptionOptions& o) {
  if (frames < 0 || markers < 0) throw Error("corrupt_markers: negative frame or marker count");
  if (frames > 0 && markers > 0 && clean == nullptr) throw Error("corrupt_markers: no clean positions");
  if (!(o.occlusion_sigma >= 0) || !(o.shift_sigma >= 0) || !(o.clip_sigmas > 0) || !(o.shift_beta_m >= 0))
    throw Error("corruption options: sigmas and beta must be >= 0 and clip_sigmas > 0");
  if (o.clip_sigmas * std::max(o.occlusion_sigma, o.shift_sigma) > 1.0)
    throw Error("corruption options: clip_sigmas * sigma must be <= 1 (it is a probability)");
  if (!(o.gap_fraction >= 0) || !(o.gap_fraction < 1))
    throw Error("corruption options: gap_fraction must be in [0, 1)");
  if (o.gap_fraction > 0 && o.gap_lengths.empty())
    throw Error("corruption options: gap_fraction > 0 needs a gap length distribution");

  const size_t n = static_cast<size_t>(frames) * markers;
  CorruptionResult r;
  r.frames = frames;
  r.markers = markers;
  r.positions.assign(n, Eigen::Vector3f::Zero());
  r.visible.assign(n, 0);
  r.random_occluded.assign(n, 0);
  r.gap_occluded.assign(n, 0);
  r.shifted.assign(n, 0);

  // 2. Long gaps, one independent stream per marker.
  if (o.gap_fraction > 0) {
    const double mean = o.gap_lengths.mean();
    const double p_start = std::min(1.0, o.gap_fraction / (mean * (1.0 - o.gap_fraction)));
    for (int k = 0; k < markers; ++k) {
      std::mt19937_64 g(splitmix64(o.seed ^ (static_cast<std::uint64_t>(k) + 1) * 0x9E3779B97F4A7C15ull));
      int f = 0;
      while (f < frames) {
        if (uniform01(g) < p_start) {
          const int len = o.gap_lengths.sample(g);
          for (int e = std::min(frames, f + len); f < e; ++f) r.gap_occluded[static_cast<size_t>(f) * markers + k] = 1;
          // the frame after a gap is visible (gaps are maximal runs)
        }
        ++f;
      }
    }
  }

  // 1 and 3. Random occlusion and shift, one stream.
  std::mt19937_64 rng(o.seed);
  const double beta = o.shift_beta_m;
  for (int f = 0; f < frames; ++f) {
    const double a_occ = clipped_alpha(rng, o.occlusion_sigma, o.clip_sigmas);
    const double a_shift = clipped_alpha(rng, o.shift_sigma, o.clip_sigmas);
    for (int k = 0; k < markers; ++k) {
      const size_t i = static_cast<size_t>(f) * markers + k;
      const double u_occ = uniform01(rng), u_shift = uniform01(rng);
      const double dx = uniform01(rng), dy = uniform01(rng), dz = uniform01(rng);
      const bool traced = visible_in == nullptr || visible_in[i] != 0;
      const bool rand_hidden = u_occ < a_occ;
      r.random_occluded[i] = rand_hidden;
      if (!traced || rand_hidden || r.gap_occluded[i]) continue;
      r.visible[i] = 1;
      Eigen::Vector3f p = clean[i];
      if (u_shift < a_shift) {
        r.shifted[i] = 1;
        p += Eigen::Vector3f(static_cast<float>((2 * dx - 1) * beta), static_cast<float>((2 * dy - 1) * beta),
                             static_cast<float>((2 * dz - 1) * beta));
      }
      r.positions[i] = p;
    }
  }
  return r;
}

}  // namespace omc
