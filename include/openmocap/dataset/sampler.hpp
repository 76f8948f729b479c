#pragma once
// Occlusion-weighted frame sampler: the paper oversamples heavily occluded
// frames (CMU-Occlu, Sec. 3) because they are rare. Frame f of shard s gets
// the weight
//     w(s, f) = 1 + alpha * o(s, f)^gamma,
// o = the fraction of the frame's markers that are not visible (1 - mean of
// `visible`), and is drawn with probability w / sum(w). Defaults alpha = 9,
// gamma = 1: a frame with every marker hidden is drawn 10 times as often as
// a fully visible one, a frame with 20 % hidden 2.8 times. alpha = 0 is
// uniform sampling. A shard may be added with a weight `scale` that
// multiplies the weights of all its frames (train --data-weight: e.g. more
// of the folders whose poses are captured ones, fewer of the jittered ones).
#include <cstdint>
#include <random>
#include <vector>

#include "openmocap/dataset/shard.hpp"

namespace omc {

struct OcclusionSamplerOptions {
  double alpha = 9.0;
  double gamma = 1.0;
};

struct FrameRef {
  int shard = 0;  ///< index in the order shards were added
  int frame = 0;
};

class OcclusionSampler {
 public:
  explicit OcclusionSampler(OcclusionSamplerOptions options = {});
  /// Adds one shard's frames (frame_occluded_fraction()), each weight times
  /// `scale` (finite, > 0; else omc::Error); returns its index.
  int add(const Shard& shard, double scale = 1.0);
  /// Adds per-frame occluded fractions directly (each in [0, 1]).
  int add(const std::vector<double>& frame_occluded_fraction, double scale = 1.0);

  std::int64_t frames() const { return static_cast<std::int64_t>(refs_.size()); }
  /// Normalised probability of frame i (in the order added).
  double probability(std::int64_t i) const;
  const FrameRef& frame(std::int64_t i) const { return refs_.at(static_cast<size_t>(i)); }
  /// One frame, by inverse CDF on one 53-bit uniform (deterministic for the
  /// generator's state on every platform). Throws omc::Error when empty.
  FrameRef sample(std::mt19937_64& rng) const;
  /// `n` frames drawn with replacement from a generator seeded with `seed`.
  std::vector<FrameRef> sample(std::int64_t n, std::uint64_t seed) const;
  /// Weight formula alone.
  double weight(double occluded_fraction) const;

 private:
  OcclusionSamplerOptions options_;
  std::vector<FrameRef> refs_;
  std::vector<double> cdf_;  ///< cumulative unnormalised weights
  int shards_ = 0;
};

}  // namespace omc
