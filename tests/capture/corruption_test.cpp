// Corruption on top of ray tracing: fractions, reproducibility, shift bound,
// gap sampler, and the defaults against the official OpenMoCap test data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "openmocap/capture/corruption.hpp"
#include "openmocap/capture/occlusion_stats.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/npz.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

std::vector<Eigen::Vector3f> clean_points(int F, int K) {
  std::vector<Eigen::Vector3f> p(static_cast<size_t>(F) * K);
  for (size_t i = 0; i < p.size(); ++i) p[i] = Eigen::Vector3f(0.01f * (i % 97), 1.0f + 0.001f * (i % 13), 0.5f);
  return p;
}

TEST(Corruption, ExpectedFractionFormula) {
  // E[min(|Z|, 2)] = sqrt(2/pi)(1 - e^-2) + 2 P(|Z| > 2) = 0.78089...
  EXPECT_NEAR(expected_clipped_half_normal_mean(1.0, 2.0), 0.78089, 1e-4);
  EXPECT_NEAR(expected_clipped_half_normal_mean(0.1, 2.0), 0.078089, 1e-5);
  // No clipping: E|Z| = sqrt(2/pi).
  EXPECT_NEAR(expected_clipped_half_normal_mean(1.0, 50.0), std::sqrt(2.0 / M_PI), 1e-9);
  // Monte Carlo with the same generator.
  std::mt19937_64 rng(7);
  double s = 0;
  const int n = 400000;
  for (int i = 0; i < n; ++i) s += std::min(std::fabs(standard_normal(rng)), 2.0);
  EXPECT_NEAR(s / n, 0.78089, 0.004);
}

TEST(Corruption, DefaultFractionsOverManyFrames) {
  const int F = 20000, K = 56;
  auto clean = clean_points(F, K);
  CorruptionOptions o;  // defaults
  o.seed = 12345;
  auto r = corrupt_markers(F, K, clean.data(), nullptr, o);
  const double expected = expected_clipped_half_normal_mean(0.1, 2.0);  // 0.0781
  EXPECT_NEAR(r.hidden_fraction(), expected, 0.004);
  EXPECT_NEAR(r.shifted_fraction_of_visible(), expected, 0.004);
  // The per-frame probability never exceeds 2 sigma: no frame can have far
  // more than 20 % hidden (binomial tail at K = 56 allows up to ~35 %).
  for (int f = 0; f < F; ++f) {
    int hidden = 0;
    for (int k = 0; k < K; ++k) hidden += !r.visible[static_cast<size_t>(f) * K + k];
    ASSERT_LE(hidden, 24) << "frame " << f;
  }
}

TEST(Corruption, FlagsAndPositionsAreConsistent) {
  const int F = 500, K = 41;
  auto clean = clean_points(F, K);
  std::vector<std::uint8_t> traced(static_cast<size_t>(F) * K, 1);
  for (size_t i = 0; i < traced.size(); i += 7) traced[i] = 0;  // ray-traced occlusion
  CorruptionOptions o;
  o.seed = 3;
  o.shift_beta_m = 0.05;
  auto r = corrupt_markers(F, K, clean.data(), traced.data(), o);
  size_t shifted = 0;
  for (size_t i = 0; i < traced.size(); ++i) {
    if (!traced[i]) { EXPECT_FALSE(r.visible[i]) << i; } // ray tracing always wins
    if (!r.visible[i]) {
      EXPECT_TRUE(r.positions[i].isZero()) << i;
      EXPECT_FALSE(r.shifted[i]);
      continue;
    }
    const Eigen::Vector3f d = r.positions[i] - clean[i];
    if (r.shifted[i]) {
      ++shifted;
      EXPECT_LE(d.cwiseAbs().maxCoeff(), 0.05f + 1e-6f) << i;
      EXPECT_GT(d.cwiseAbs().maxCoeff(), 0.0f);
    } else {
      EXPECT_TRUE(d.isZero()) << i;
    }
  }
  EXPECT_GT(shifted, 100u);
}

TEST(Corruption, ShiftIsUniformAndBoundedByBeta) {
  const int F = 5000, K = 20;
  auto clean = clean_points(F, K);
  CorruptionOptions o;
  o.occlusion_sigma = 0;
  o.shift_sigma = 0.5;  // 2 sigma = 1: many shifts
  o.shift_beta_m = 0.1;
  o.seed = 99;
  auto r = corrupt_markers(F, K, clean.data(), nullptr, o);
  EXPECT_DOUBLE_EQ(r.hidden_fraction(), 0.0);
  double maxabs = 0, sum = 0, sumsq = 0;
  size_t n = 0;
  for (size_t i = 0; i < r.visible.size(); ++i) {
    if (!r.shifted[i]) continue;
    Eigen::Vector3f d = r.positions[i] - clean[i];
    for (int a = 0; a < 3; ++a) maxabs = std::max(maxabs, double(std::fabs(d[a]))), sum += d[a], sumsq += d[a] * d[a], ++n;
  }
  ASSERT_GT(n, 10000u);
  EXPECT_LE(maxabs, 0.1 + 1e-6);
  EXPECT_GT(maxabs, 0.099);
  EXPECT_NEAR(sum / n, 0.0, 0.002);
  EXPECT_NEAR(sumsq / n, 0.01 / 3.0, 0.0002);  // variance of U(-b, b) = b^2 / 3
}

TEST(Corruption, ReproducibleForASeedAndDifferentAcrossSeeds) {
  const int F = 300, K = 30;
  auto clean = clean_points(F, K);
  CorruptionOptions o;
  o.seed = 42;
  o.gap_fraction = 0.05;
  o.gap_lengths = GapLengthDistribution::geometric(8.0);
  auto a = corrupt_markers(F, K, clean.data(), nullptr, o);
  auto b = corrupt_markers(F, K, clean.data(), nullptr, o);
  EXPECT_EQ(a.visible, b.visible);
  EXPECT_EQ(a.shifted, b.shifted);
  EXPECT_EQ(a.gap_occluded, b.gap_occluded);
  for (size_t i = 0; i < a.positions.size(); ++i) ASSERT_EQ(a.positions[i], b.positions[i]);
  o.seed = 43;
  auto c = corrupt_markers(F, K, clean.data(), nullptr, o);
  EXPECT_NE(a.visible, c.visible);
  EXPECT_NE(a.shifted, c.shifted);
  // Turning gaps off leaves the random occlusion and shift draws unchanged.
  o.seed = 42;
  o.gap_fraction = 0;
  auto d = corrupt_markers(F, K, clean.data(), nullptr, o);
  EXPECT_EQ(a.random_occluded, d.random_occluded);
  // The generator is fully specified: the standard fixes the 10000th output.
  std::mt19937_64 rng;
  rng.discard(9999);
  EXPECT_EQ(rng(), 9981545732273789042ull);
}

TEST(Corruption, GapSamplerMatchesDistribution) {
  GapLengthDistribution d(std::map<int, double>{{1, 0.5}, {3, 0.25}, {50, 0.25}});
  EXPECT_NEAR(d.mean(), 0.5 + 0.75 + 12.5, 1e-12);
  std::mt19937_64 rng(5);
  std::map<int, int> seen;
  const int n = 200000;
  double s = 0;
  for (int i = 0; i < n; ++i) {
    int l = d.sample(rng);
    ++seen[l];
    s += l;
  }
  EXPECT_EQ(seen.size(), 3u);
  EXPECT_NEAR(seen[1] / double(n), 0.5, 0.005);
  EXPECT_NEAR(seen[50] / double(n), 0.25, 0.005);
  EXPECT_NEAR(s / n, d.mean(), 0.15);

  auto g = GapLengthDistribution::geometric(6.0);
  EXPECT_NEAR(g.mean(), 6.0, 1e-6);
  EXPECT_THROW(GapLengthDistribution(std::map<int, double>{{0, 1.0}}), Error);
  EXPECT_THROW(GapLengthDistribution(std::map<int, double>{{2, 0.0}}), Error);
}

TEST(Corruption, LongGapsMimicTheGivenLengthsAndFraction) {
  const int F = 20000, K = 20;
  auto clean = clean_points(F, K);
  // SFU-like lengths: counts of the real takes' buckets.
  std::map<int, std::int64_t> counts{{1, 150}, {3, 90}, {8, 50}, {20, 55}, {45, 7}};
  CorruptionOptions o;
  o.occlusion_sigma = 0;
  o.shift_sigma = 0;
  o.gap_fraction = 0.03;
  o.gap_lengths = GapLengthDistribution::from_counts(counts);
  o.seed = 11;
  auto r = corrupt_markers(F, K, clean.data(), nullptr, o);
  EXPECT_NEAR(r.hidden_fraction(), 0.03, 0.004);
  auto s = compute_stats(std::vector<std::string>(K, "x"), F, r.visible.data());
  // Gaps of distinct draws never merge (a visible frame follows every gap),
  // so the measured mean gap matches the distribution's mean.
  EXPECT_NEAR(s.mean_gap_frames(), o.gap_lengths.mean(), 0.6);
  for (auto& [len, n] : s.gap_lengths)
    if (len != 45) { EXPECT_TRUE(counts.count(len)) << "unexpected gap length " << len; } // 45 may be cut at the end
}

TEST(Corruption, BadOptionsThrow) {
  auto clean = clean_points(10, 3);
  CorruptionOptions o;
  o.occlusion_sigma = -1;
  EXPECT_THROW(corrupt_markers(10, 3, clean.data(), nullptr, o), Error);
  o = {};
  o.gap_fraction = 0.1;  // no distribution
  EXPECT_THROW(corrupt_markers(10, 3, clean.data(), nullptr, o), Error);
  o = {};
  o.occlusion_sigma = 0.6;  // 2 sigma > 1
  EXPECT_THROW(corrupt_markers(10, 3, clean.data(), nullptr, o), Error);
}

// The defaults against the official OpenMoCap test case (M1 against M).
TEST(Corruption, DefaultsMatchOfficialOpenMoCapData) {
  OMC_REQUIRE_DATA();
  auto z = read_npz(test::data_path("openmocap-official/78_78_33_poses_0.npz"));
  const auto& a1 = z.at("M1");
  const size_t F = a1.shape[0], K = a1.shape[1];
  auto m1 = a1.to_floats(), m = z.at("M").to_floats();
  size_t vis = 0, sh = 0;
  double maxd = 0;
  std::vector<int> per_marker(K, 0);
  for (size_t i = 0; i < F * K; ++i) {
    const float* p = &m1[3 * i];
    if (p[0] == 0 && p[1] == 0 && p[2] == 0) {
      ++per_marker[i % K];
      continue;
    }
    ++vis;
    double d = 0;
    for (int a = 0; a < 3; ++a) d = std::max(d, double(std::fabs(p[a] - m[3 * i + a])));
    if (d > 1e-6) ++sh, maxd = std::max(maxd, d);
  }
  const double shifted = double(sh) / vis;
  std::sort(per_marker.begin(), per_marker.end());
  const double median_occ = per_marker[K / 2] / double(F);
  CorruptionOptions o;
  const double expected = expected_clipped_half_normal_mean(o.occlusion_sigma, o.clip_sigmas);
  // Measured: 8.24 % shifted, max 0.0999 m; median marker occluded 7.9 %.
  EXPECT_NEAR(shifted, expected, 0.012);
  EXPECT_NEAR(median_occ, expected, 0.015);
  EXPECT_NEAR(maxd, o.shift_beta_m, 0.002);
  EXPECT_LE(maxd, o.shift_beta_m + 1e-5);
  // Our corruption of the clean markers gives the same shares (within the
  // spread of one 229-frame take).
  std::vector<Eigen::Vector3f> clean(F * K);
  for (size_t i = 0; i < F * K; ++i) clean[i] = Eigen::Vector3f(m[3 * i], m[3 * i + 1], m[3 * i + 2]);
  double occ_sum = 0, sh_sum = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    o.seed = seed;
    auto r = corrupt_markers(int(F), int(K), clean.data(), nullptr, o);
    occ_sum += r.hidden_fraction();
    sh_sum += r.shifted_fraction_of_visible();
  }
  EXPECT_NEAR(occ_sum / 20, median_occ, 0.01);
  EXPECT_NEAR(sh_sum / 20, shifted, 0.01);
}

}  // namespace
}  // namespace omc
