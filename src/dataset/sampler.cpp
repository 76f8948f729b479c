#include "openmocap/dataset/sampler.hpp"

#include <algorithm>
#include <cmath>

#include "openmocap/capture/corruption.hpp"
#include "openmocap/core/error.hpp"

namespace omc {

OcclusionSampler::OcclusionSampler(OcclusionSamplerOptions options) : options_(options) {
  if (!(options_.alpha >= 0) || !(options_.gamma > 0))
    throw Error("sampler: alpha must be >= 0 and gamma > 0");
}

double OcclusionSampler::weight(double o) const {
  o = std::clamp(o, 0.0, 1.0);
  return 1.0 + options_.alpha * std::pow(o, options_.gamma);
}

int OcclusionSampler::add(const Shard& shard, double scale) { return add(shard.frame_occluded_fraction(), scale); }

int OcclusionSampler::add(const std::vector<double>& fractions, double scale) {
  if (!(scale > 0) || !std::isfinite(scale))
    throw Error("sampler: a shard's weight scale must be a finite number > 0");
  const int s = shards_++;
  double total = cdf_.empty() ? 0.0 : cdf_.back();
  for (size_t f = 0; f < fractions.size(); ++f) {
    total += scale * weight(fractions[f]);
    cdf_.push_back(total);
    refs_.push_back({s, static_cast<int>(f)});
  }
  return s;
}

double OcclusionSampler::probability(std::int64_t i) const {
  const auto k = static_cast<size_t>(i);
  const double w = cdf_.at(k) - (k ? cdf_[k - 1] : 0.0);
  return w / cdf_.back();
}

FrameRef OcclusionSampler::sample(std::mt19937_64& rng) const {
  if (cdf_.empty()) throw Error("sampler: no frames to sample from");
  const double u = uniform01(rng) * cdf_.back();
  auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
  if (it == cdf_.end()) --it;
  return refs_[static_cast<size_t>(it - cdf_.begin())];
}

std::vector<FrameRef> OcclusionSampler::sample(std::int64_t n, std::uint64_t seed) const {
  std::mt19937_64 rng(seed);
  std::vector<FrameRef> out;
  out.reserve(static_cast<size_t>(std::max<std::int64_t>(n, 0)));
  for (std::int64_t i = 0; i < n; ++i) out.push_back(sample(rng));
  return out;
}

}  // namespace omc
