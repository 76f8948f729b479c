#include "openmocap/dataset/manifest.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "openmocap/capture/corruption.hpp"
#include "openmocap/core/error.hpp"

namespace omc {

std::uint64_t fnv1a64(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::uint64_t stable_hash(const std::string& text, std::uint64_t seed) {
  return splitmix64(fnv1a64(text) ^ splitmix64(seed));
}

std::vector<std::string> split_takes(const std::vector<std::string>& takes, const SplitOptions& o) {
  if (!(o.val_fraction >= 0 && o.val_fraction < 1 && o.test_fraction >= 0 && o.test_fraction < 1 &&
        o.val_fraction + o.test_fraction < 1))
    throw Error(fmt::format("dataset: split fractions val {} and test {} must be in [0, 1) and sum below 1",
                            o.val_fraction, o.test_fraction));
  std::vector<std::string> unique = takes;
  std::sort(unique.begin(), unique.end());
  unique.erase(std::unique(unique.begin(), unique.end()), unique.end());
  std::sort(unique.begin(), unique.end(), [&](const std::string& a, const std::string& b) {
    const auto ha = stable_hash(a, o.split_seed), hb = stable_hash(b, o.split_seed);
    return ha != hb ? ha < hb : a < b;
  });
  const int n = static_cast<int>(unique.size());
  int n_test = static_cast<int>(std::lround(o.test_fraction * n));
  int n_val = static_cast<int>(std::lround(o.val_fraction * n));
  if (n >= 3) {
    if (o.test_fraction > 0) n_test = std::max(n_test, 1);
    if (o.val_fraction > 0) n_val = std::max(n_val, 1);
  } else if (n == 2 && o.test_fraction > 0) {
    n_test = std::max(n_test, 1), n_val = 0;
  } else {
    n_test = n_val = 0;
  }
  n_val = std::min(n_val, n - n_test - 1 < 0 ? 0 : n - n_test - 1);
  std::map<std::string, std::string> split;
  for (int i = 0; i < n; ++i) split[unique[i]] = i < n_test ? "test" : i < n_test + n_val ? "val" : "train";
  std::vector<std::string> out;
  out.reserve(takes.size());
  for (const auto& t : takes) out.push_back(split.at(t));
  return out;
}

BodyShape random_body_shape(std::uint64_t seed, const std::string& split, int index) {
  std::mt19937_64 rng(stable_hash(fmt::format("body/{}/{}", split, index), seed));
  auto u = [&](double lo, double hi) { return lo + (hi - lo) * uniform01(rng); };
  BodyShape s;
  s.gender = u(0, 1);
  s.age = u(0.375, 0.75);
  s.muscle = u(0.2, 0.8);
  s.weight = u(0.2, 0.8);
  s.height = u(0.1, 0.9);
  s.proportions = u(0.3, 1.0);
  s.cupsize = u(0.2, 0.8);
  s.firmness = u(0.2, 0.8);
  double a = u(0, 1), b = u(0, 1), c = u(0, 1);
  const double sum = a + b + c > 1e-9 ? a + b + c : 1.0;
  s.african = a / sum, s.asian = b / sum, s.caucasian = c / sum;
  if (a + b + c <= 1e-9) s.african = s.asian = s.caucasian = 1.0 / 3;
  return s;
}

Json body_shape_to_json(const BodyShape& s) {
  return {{"gender", s.gender},     {"age", s.age},           {"muscle", s.muscle},
          {"weight", s.weight},     {"height", s.height},     {"proportions", s.proportions},
          {"cupsize", s.cupsize},   {"firmness", s.firmness}, {"african", s.african},
          {"asian", s.asian},       {"caucasian", s.caucasian}};
}

DatasetPlan plan_dataset(const std::vector<std::filesystem::path>& files, int shapes, std::uint64_t seed,
                         const std::string& layout, const std::string& rig, int process_count,
                         const SplitOptions& options) {
  if (shapes < 1) throw Error("dataset: --shapes must be at least 1");
  if (process_count < 1) throw Error("dataset: the process count of --shard i/N must be at least 1");
  DatasetPlan plan;
  std::vector<std::string> takes;
  for (const auto& f : files) {
    PlannedMotion m;
    m.file = f;
    m.take = f.stem().string();
    const auto parent = f.parent_path().filename().string();
    m.id = (parent.empty() ? std::string("motion") : parent) + "-" + m.take;
    takes.push_back(m.take);
    plan.motions.push_back(std::move(m));
  }
  {
    std::map<std::string, int> seen;
    for (auto& m : plan.motions)
      if (seen[m.id]++) m.id += fmt::format("-{}", seen[m.id] - 1);
  }
  const auto splits = split_takes(takes, options);
  for (size_t i = 0; i < plan.motions.size(); ++i) plan.motions[i].split = splits[i];
  std::map<std::string, std::vector<int>> pool;
  for (const auto& s : kSplitNames)
    for (int b = 0; b < shapes; ++b) {
      PlannedBody body;
      body.split = s;
      body.index = b;
      body.id = fmt::format("{}-b{:02d}", s, b);
      body.shape = random_body_shape(seed, s, b);
      pool[s].push_back(static_cast<int>(plan.bodies.size()));
      plan.bodies.push_back(std::move(body));
    }
  auto sanitize = [](std::string s) {
    for (char& c : s)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
    return s;
  };
  for (int m = 0; m < static_cast<int>(plan.motions.size()); ++m)
    for (int b : pool[plan.motions[m].split]) {
      PlannedShard s;
      s.index = static_cast<int>(plan.shards.size());
      s.motion = m;
      s.body = b;
      s.process = s.index % process_count;
      s.split = plan.motions[m].split;
      s.file = sanitize(fmt::format("{}__{}__{}__{}", plan.motions[m].id, plan.bodies[b].id, layout, rig)) + ".npz";
      plan.shards.push_back(std::move(s));
    }
  return plan;
}

Json manifest_json(const DatasetPlan& plan, const Json& settings) {
  Json j;
  j["format"] = "openmocap-dataset";
  j["version"] = 1;
  j["settings"] = settings;
  Json motions = Json::object(), bodies = Json::object();
  for (const auto& s : kSplitNames) motions[s] = Json::array(), bodies[s] = Json::array();
  std::map<std::string, std::vector<std::string>> takes;
  for (const auto& m : plan.motions) takes[m.split].push_back(m.take);
  for (auto& [s, t] : takes) {
    std::sort(t.begin(), t.end());
    t.erase(std::unique(t.begin(), t.end()), t.end());
    motions[s] = t;
  }
  for (const auto& b : plan.bodies) {
    auto v = b.shape.vector();
    bodies[b.split].push_back({{"id", b.id}, {"shape", body_shape_to_json(b.shape)}, {"body_shape", v}});
  }
  j["splits"] = {{"rule",
                  "motions split by take (file stem), bodies by construction (one pool of shapes per split); a "
                  "shard pairs a motion with a body of the same split, so train = train motion x train body, "
                  "val = val x val, test = test x test"},
                 {"motions", motions},
                 {"bodies", bodies}};
  Json shards = Json::array();
  for (const auto& s : plan.shards) {
    const auto& m = plan.motions[s.motion];
    shards.push_back({{"index", s.index},
                      {"file", s.file},
                      {"split", s.split},
                      {"motion", m.id},
                      {"take", m.take},
                      {"motion_file", m.file.string()},
                      {"body", plan.bodies[s.body].id},
                      {"process", s.process}});
  }
  j["shards"] = shards;
  return j;
}

}  // namespace omc
