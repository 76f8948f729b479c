// Test conditions of `openmocap compare`: the stored input, the ray-traced
// mask alone and random occlusion alone, from one in-memory shard.
#include "openmocap/compare/test_conditions.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc {
namespace {

/// F frames, K markers on a slow helix; a ray mask hiding marker k in the
/// frames where (f + 3k) % 10 < 2 (20 %), then the stored mask hides a few
/// more and shifts one marker by 5 cm.
Shard helix_shard(int F = 400, int K = 41) {
  Shard s;
  s.allocate(F, K, 2);
  s.parents = {-1, 0};
  s.joint_names = {"Hips", "LowerBack"};
  s.rest_joints.assign(6, 0.f);
  s.rest_markers.assign(static_cast<size_t>(K) * 3, 0.f);
  for (int k = 0; k < K; ++k) s.marker_names[k] = "M" + std::to_string(k);
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(f) * K + k;
      s.M[3 * i] = std::cos(0.01f * f + k);
      s.M[3 * i + 1] = std::sin(0.01f * f + k);
      s.M[3 * i + 2] = 0.02f * k;
      s.ray_occluded[i] = (f + 3 * k) % 10 < 2;
      s.visible[i] = !s.ray_occluded[i] && (f + k) % 13 != 0;
      const float shift = (k == 5) ? 0.05f : 0.f;
      if (s.visible[i])
        for (int a = 0; a < 3; ++a) s.M1[3 * i + a] = s.M[3 * i + a] + (a == 0 ? shift : 0.f);
    }
  return s;
}

Json manifest_with(double occ, double shift) {
  return Json{{"settings", {{"corruption", {{"occlusion_sigma", occ}, {"shift_sigma", shift}, {"shift_beta_m", 0.1},
                                            {"clip_sigmas", 2.0}}}}}};
}

TEST(TestConditions, NamesParseAndUnknownIsRefused) {
  for (ConditionKind k : all_conditions()) EXPECT_EQ(parse_condition(condition_name(k)), k);
  try {
    parse_condition("cmu-occlu");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown test condition 'cmu-occlu'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ray+random"), std::string::npos) << e.what();
  }
}

TEST(TestConditions, RatesComeFromTheManifestUnlessGiven) {
  ConditionOptions o;
  Json r = condition_rates(manifest_with(0.2, 0.05), o);
  EXPECT_DOUBLE_EQ(r["occlusion_sigma"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(r["shift_sigma"].get<double>(), 0.05);
  o.occlusion_sigma = 0.0;
  r = condition_rates(manifest_with(0.2, 0.05), o);
  EXPECT_DOUBLE_EQ(r["occlusion_sigma"].get<double>(), 0.0);
  // No settings: the corruption defaults (Holden's 0.1 / 0.1 / 0.1 m).
  r = condition_rates(Json::object(), ConditionOptions{});
  EXPECT_DOUBLE_EQ(r["occlusion_sigma"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(r["shift_beta_m"].get<double>(), 0.1);
}

TEST(TestConditions, StoredInputIsM1WhereVisible) {
  const Shard s = helix_shard();
  const auto in = make_condition_input(s, "a.npz", ConditionKind::RayRandom, condition_rates(Json::object(), {}), {});
  ASSERT_EQ(in.visible.size(), s.visible.size());
  for (size_t i = 0; i < s.visible.size(); ++i) {
    ASSERT_EQ(in.visible[i], s.visible[i]);
    if (s.visible[i])
      EXPECT_EQ(in.positions[i], Vec3f(s.M1[3 * i], s.M1[3 * i + 1], s.M1[3 * i + 2]));
    else
      EXPECT_FALSE(in.positions[i].allFinite());
  }
  EXPECT_DOUBLE_EQ(in.occluded_fraction(), s.occluded_fraction());
  EXPECT_DOUBLE_EQ(in.frame_occluded_fraction(7), s.frame_occluded_fraction()[7]);
}

TEST(TestConditions, RayOnlyKeepsTheRayMaskAndRedrawsShiftNoise) {
  const Shard s = helix_shard();
  const Json rates = condition_rates(manifest_with(0.1, 0.1), {});
  const auto in = make_condition_input(s, "a.npz", ConditionKind::Ray, rates, {});
  std::int64_t shifted = 0, visible = 0;
  for (size_t i = 0; i < s.visible.size(); ++i) {
    ASSERT_EQ(in.visible[i], s.ray_occluded[i] ? 0 : 1) << i;
    if (!in.visible[i]) {
      EXPECT_FALSE(in.positions[i].allFinite());
      continue;
    }
    ++visible;
    const Vec3f clean(s.M[3 * i], s.M[3 * i + 1], s.M[3 * i + 2]);
    const Vec3f d = in.positions[i] - clean;
    EXPECT_LE(d.cwiseAbs().maxCoeff(), 0.1f + 1e-6f);
    shifted += d.norm() > 0 ? 1 : 0;
  }
  // E[shifted] = 7.81 % of the visible samples (clipped half-normal, sigma 0.1).
  const double frac = static_cast<double>(shifted) / visible;
  EXPECT_GT(frac, 0.04);
  EXPECT_LT(frac, 0.12);
  // No random occlusion: exactly the ray-traced fraction (20 %).
  EXPECT_NEAR(in.occluded_fraction(), 0.2, 1e-12);
}

TEST(TestConditions, RandomOnlyIgnoresRaysAtTheDatasetRateAndIsSeeded) {
  const Shard s = helix_shard();
  const Json rates = condition_rates(manifest_with(0.1, 0.1), {});
  ConditionOptions o;
  o.seed = 9;
  const auto a = make_condition_input(s, "a.npz", ConditionKind::Random, rates, o);
  // 7.81 % expected over 400 x 41 samples; the per-frame rate varies.
  EXPECT_GT(a.occluded_fraction(), 0.05);
  EXPECT_LT(a.occluded_fraction(), 0.11);
  std::int64_t hidden_by_rays_but_seen = 0;
  for (size_t i = 0; i < s.visible.size(); ++i) hidden_by_rays_but_seen += s.ray_occluded[i] && a.visible[i];
  EXPECT_GT(hidden_by_rays_but_seen, 0);
  // Deterministic for (seed, file, condition); another seed or file differs.
  const auto again = make_condition_input(s, "a.npz", ConditionKind::Random, rates, o);
  EXPECT_EQ(a.visible, again.visible);
  EXPECT_EQ(a.seed, again.seed);
  const auto other_file = make_condition_input(s, "b.npz", ConditionKind::Random, rates, o);
  EXPECT_NE(a.visible, other_file.visible);
  o.seed = 10;
  EXPECT_NE(a.visible, make_condition_input(s, "a.npz", ConditionKind::Random, rates, o).visible);
  EXPECT_NE(condition_seed(9, "a.npz", ConditionKind::Random), condition_seed(9, "a.npz", ConditionKind::Ray));
  // Rate 0: nothing hidden.
  Json none = rates;
  none["occlusion_sigma"] = 0.0;
  EXPECT_EQ(make_condition_input(s, "a.npz", ConditionKind::Random, none, o).occluded_fraction(), 0.0);
}

TEST(TestConditions, BadShardOrRatesNameTheFile) {
  Shard s = helix_shard(20, 4);
  Json bad = condition_rates(Json::object(), {});
  bad["occlusion_sigma"] = 0.9;  // clip 2 x 0.9 > 1: not a probability
  try {
    make_condition_input(s, "odd.npz", ConditionKind::Random, bad, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("odd.npz"), std::string::npos) << e.what();
  }
  s.ray_occluded.pop_back();
  EXPECT_THROW(make_condition_input(s, "odd.npz", ConditionKind::Ray, condition_rates(Json::object(), {}), {}), Error);
}

}  // namespace
}  // namespace omc
