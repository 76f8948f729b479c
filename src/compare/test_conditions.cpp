// Test conditions of `openmocap compare` from one dataset shard.
#include "openmocap/compare/test_conditions.hpp"

#include <fmt/format.h>

#include <cmath>

#include "openmocap/capture/corruption.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/dataset/manifest.hpp"

namespace omc {

const char* condition_name(ConditionKind kind) {
  switch (kind) {
    case ConditionKind::RayRandom: return "ray+random";
    case ConditionKind::Ray: return "ray";
    case ConditionKind::Random: return "random";
  }
  return "?";
}

const std::vector<ConditionKind>& all_conditions() {
  static const std::vector<ConditionKind> k = {ConditionKind::RayRandom, ConditionKind::Ray, ConditionKind::Random};
  return k;
}

ConditionKind parse_condition(const std::string& name) {
  std::string known;
  for (ConditionKind k : all_conditions()) {
    if (name == condition_name(k)) return k;
    known += (known.empty() ? "" : ", ") + std::string(condition_name(k));
  }
  throw Error(fmt::format("compare: unknown test condition '{}' (known: {})", name, known));
}

std::string condition_description(ConditionKind kind) {
  switch (kind) {
    case ConditionKind::RayRandom:
      return "the stored input (M1 where `visible`): ray-traced occlusion, then random occlusion and shift noise, "
             "as the dataset was made";
    case ConditionKind::Ray:
      return "ray-traced occlusion only (visible = !ray_occluded), clean markers M plus shift noise redrawn at the "
             "dataset's rate";
    case ConditionKind::Random:
      return "random occlusion and shift noise at the dataset's rates on clean markers M, every ray visible";
  }
  return "";
}

Json condition_rates(const Json& manifest, const ConditionOptions& o) {
  const CorruptionOptions defaults;
  Json stored = Json::object();
  if (manifest.is_object() && manifest.contains("settings") && manifest["settings"].is_object() &&
      manifest["settings"].contains("corruption") && manifest["settings"]["corruption"].is_object())
    stored = manifest["settings"]["corruption"];
  auto pick = [&](double given, const char* key, double fallback) {
    if (given >= 0) return given;
    if (stored.contains(key) && stored[key].is_number()) return stored[key].get<double>();
    return fallback;
  };
  return Json{{"occlusion_sigma", pick(o.occlusion_sigma, "occlusion_sigma", defaults.occlusion_sigma)},
              {"shift_sigma", pick(o.shift_sigma, "shift_sigma", defaults.shift_sigma)},
              {"shift_beta_m", pick(o.shift_beta_m, "shift_beta_m", defaults.shift_beta_m)},
              {"clip_sigmas", pick(o.clip_sigmas, "clip_sigmas", defaults.clip_sigmas)}};
}

std::uint64_t condition_seed(std::uint64_t seed, const std::string& shard_file, ConditionKind kind) {
  return splitmix64(seed ^ splitmix64(fnv1a64(shard_file) + static_cast<std::uint64_t>(kind) + 1));
}

double ConditionInput::occluded_fraction() const {
  if (visible.empty()) return 0.0;
  std::int64_t hidden = 0;
  for (auto v : visible) hidden += v ? 0 : 1;
  return static_cast<double>(hidden) / static_cast<double>(visible.size());
}

double ConditionInput::frame_occluded_fraction(int f) const {
  if (markers == 0) return 0.0;
  int hidden = 0;
  for (int k = 0; k < markers; ++k) hidden += visible[static_cast<size_t>(f) * markers + k] ? 0 : 1;
  return static_cast<double>(hidden) / markers;
}

ConditionInput make_condition_input(const Shard& s, const std::string& file, ConditionKind kind, const Json& rates,
                                    const ConditionOptions& o) {
  s.check(file);
  const int F = s.frames, K = s.markers;
  const size_t n = static_cast<size_t>(F) * K;
  ConditionInput in;
  in.kind = kind;
  in.frames = F;
  in.markers = K;
  in.positions.assign(n, Vec3f::Constant(NAN));
  in.visible.assign(n, 0);
  if (kind == ConditionKind::RayRandom) {
    for (size_t i = 0; i < n; ++i) {
      in.visible[i] = s.visible[i] ? 1 : 0;
      if (in.visible[i]) in.positions[i] = Vec3f(s.M1[3 * i], s.M1[3 * i + 1], s.M1[3 * i + 2]);
    }
    return in;
  }
  CorruptionOptions c;
  c.occlusion_sigma = kind == ConditionKind::Random ? rates.at("occlusion_sigma").get<double>() : 0.0;
  c.shift_sigma = rates.at("shift_sigma").get<double>();
  c.shift_beta_m = rates.at("shift_beta_m").get<double>();
  c.clip_sigmas = rates.at("clip_sigmas").get<double>();
  c.seed = condition_seed(o.seed, file, kind);
  in.seed = c.seed;
  std::vector<Vec3f> clean(n);
  for (size_t i = 0; i < n; ++i) clean[i] = Vec3f(s.M[3 * i], s.M[3 * i + 1], s.M[3 * i + 2]);
  std::vector<std::uint8_t> ray;
  if (kind == ConditionKind::Ray) {
    ray.resize(n);
    for (size_t i = 0; i < n; ++i) ray[i] = s.ray_occluded[i] ? 0 : 1;
  }
  CorruptionResult r;
  try {
    r = corrupt_markers(F, K, clean.data(), ray.empty() ? nullptr : ray.data(), c);
  } catch (const Error& e) {
    throw Error::in_file(file, std::string("compare: condition ") + condition_name(kind) + ": " + e.what());
  }
  for (size_t i = 0; i < n; ++i) {
    in.visible[i] = r.visible[i];
    if (r.visible[i]) in.positions[i] = r.positions[i];
  }
  return in;
}

}  // namespace omc
