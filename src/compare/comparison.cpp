// One comparison run: every method on the same frames under every condition.
#include "openmocap/compare/comparison.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <memory>
#include <thread>

#include "openmocap/core/error.hpp"
#include "openmocap/train/evaluation.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Scores of one method under one condition.
struct Score {
  explicit Score(const std::vector<int>& parents)
      : all(parents), buckets(frame_bucket_names().size(), MetricsAccumulator(parents)) {}
  MetricsAccumulator all;
  std::vector<MetricsAccumulator> buckets;
  std::int64_t invalid = 0, solved = 0;
  double solve_seconds = 0;
  Json per_shard = Json::array();
};

struct MethodRun {
  MethodSpec spec;
  const MethodKind* kind = nullptr;
  std::unique_ptr<CompareMethod> method;
  double load_seconds = 0, prepare_seconds = 0;
  std::vector<Score> scores;  ///< per condition
};

struct ConditionTotals {
  std::int64_t hidden = 0, samples = 0, frames = 0, excluded = 0;
};

struct Item {
  const ShardReader* reader;
  int index;
  int folder;
};

Json bucket_json(const std::vector<MetricsAccumulator>& b) {
  Json out = Json::array();
  for (size_t i = 0; i < b.size(); ++i) {
    Json j = b[i].result().to_json();
    j["name"] = frame_bucket_names()[i];
    out.push_back(j);
  }
  return out;
}

}  // namespace

std::string machine_description() {
  std::string cpu = "unknown CPU";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      if (c != std::string::npos) cpu = line.substr(line.find_first_not_of(" \t", c + 1));
      break;
    }
  }
  return fmt::format("{}, {} logical cores", cpu, std::thread::hardware_concurrency());
}

Json run_comparison(const CompareOptions& o) {
  const auto t_start = Clock::now();
  if (o.data.empty()) throw Error("compare: no --data folder");
  const std::vector<MethodSpec> specs = parse_method_specs(o.solvers);
  std::vector<ConditionKind> conds;
  for (ConditionKind c : o.conditions)
    if (std::find(conds.begin(), conds.end(), c) == conds.end()) conds.push_back(c);
  if (conds.empty()) throw Error("compare: no test condition");
  if (o.max_shards < 0 || o.max_frames < 0) throw Error("compare: --max-shards and --max-frames must be >= 0");

  // Shards first: a folder without a test split fails before models load.
  std::vector<std::unique_ptr<ShardReader>> readers;
  std::vector<Json> rates;
  std::vector<Item> items;
  Json datasets = Json::array();
  for (size_t d = 0; d < o.data.size(); ++d) {
    readers.push_back(std::make_unique<ShardReader>(o.data[d]));
    const ShardReader& r = *readers.back();
    rates.push_back(condition_rates(r.manifest(), o.condition));
    std::vector<int> idx;
    if (o.split == "all")
      for (int i = 0; i < r.size(); ++i) idx.push_back(i);
    else
      idx = r.split(o.split);
    int present = 0;
    for (int i : idx)
      if (r.exists(i)) {
        items.push_back({&r, i, static_cast<int>(d)});
        ++present;
      }
    const Json& settings = r.manifest().contains("settings") ? r.manifest()["settings"] : Json::object();
    datasets.push_back(Json{{"dir", fs::absolute(o.data[d]).lexically_normal().string()},
                            {"split_shards", present},
                            {"seed", settings.value("seed", Json())},
                            {"split_seed", settings.value("split_seed", Json())},
                            {"layout", settings.value("layout", Json())},
                            {"rig", settings.value("rig", Json())},
                            {"rates", rates.back()}});
  }
  if (items.empty()) {
    std::string dirs;
    for (const auto& d : o.data) dirs += (dirs.empty() ? "" : ", ") + d.string();
    throw Error(fmt::format("compare: no shard of split '{}' in {} (a dataset made by `openmocap synth` has "
                            "train/val/test splits in manifest.json)",
                            o.split, dirs));
  }
  std::vector<Item> selected;
  const size_t n_all = items.size();
  if (o.max_shards > 0 && static_cast<size_t>(o.max_shards) < n_all) {
    for (int i = 0; i < o.max_shards; ++i) selected.push_back(items[static_cast<size_t>(i) * n_all / o.max_shards]);
  } else {
    selected = items;
  }

  std::vector<MethodRun> runs;
  for (const auto& s : specs) {
    MethodRun r;
    r.spec = s;
    r.kind = &find_method_kind(s.kind, s.text);
    const auto t0 = Clock::now();
    r.method = make_method(s, o.methods);
    r.load_seconds = seconds_since(t0);
    runs.push_back(std::move(r));
  }

  std::vector<ConditionTotals> totals(conds.size());
  Json shards_json = Json::array();
  std::vector<int> parents;
  std::vector<SolverModel::Output> out;
  std::vector<Vec3> jg, mg;
  std::vector<Mat3> rp, rg;
  for (size_t si = 0; si < selected.size(); ++si) {
    const Item& it = selected[si];
    const ShardEntry& e = it.reader->entries()[it.index];
    const std::string name = (it.reader->dir() / e.file).string();
    const Shard s = it.reader->load(it.index);
    s.check(name);
    for (auto& r : runs) check_shard_matches_model(s, r.method->config(), name);
    if (parents.empty()) {
      parents.assign(s.parents.begin(), s.parents.end());
      for (auto& r : runs)
        for (size_t c = 0; c < conds.size(); ++c) r.scores.emplace_back(parents);
    } else if (!std::equal(parents.begin(), parents.end(), s.parents.begin(), s.parents.end())) {
      throw Error::in_file(name, "compare: the skeleton's parents differ from the first shard's");
    }
    const int K = s.markers, J = s.joints;
    const int W = o.max_frames > 0 ? std::min(o.max_frames, s.frames) : s.frames;
    shards_json.push_back(Json{{"data", datasets[it.folder]["dir"]},
                               {"file", e.file},
                               {"motion", e.motion},
                               {"body", e.body},
                               {"frames", s.frames},
                               {"window", Json::array({0, W})}});
    rp.resize(J);
    for (size_t c = 0; c < conds.size(); ++c) {
      const ConditionInput ci = make_condition_input(s, e.file, conds[c], rates[it.folder], o.condition);
      std::vector<std::uint8_t> include(W);
      ConditionTotals& tot = totals[c];
      for (int f = 0; f < W; ++f) {
        int usable = 0;
        for (int k = 0; k < K; ++k) usable += ci.visible[static_cast<size_t>(f) * K + k];
        include[f] = usable > 0;
        tot.hidden += K - usable;
        tot.samples += K;
        ++tot.frames;
        tot.excluded += include[f] ? 0 : 1;
      }
      MethodInput in;
      in.shard = &s;
      in.shard_file = name;
      in.condition = condition_name(conds[c]);
      in.first_frame = 0;
      in.frames = W;
      in.markers = K;
      in.positions = ci.positions.data();
      in.visible = ci.visible.data();
      in.fps = s.fps;
      std::string line = fmt::format("compare: shard {}/{} {} ({} frames) {}:", si + 1, selected.size(), e.file, W,
                                     in.condition);
      for (auto& r : runs) {
        Score& sc = r.scores[c];
        auto t0 = Clock::now();
        r.method->prepare(in);
        r.prepare_seconds += seconds_since(t0);
        t0 = Clock::now();
        r.method->solve(in, out);
        const double inner_setup = r.method->last_solve_setup_seconds();
        sc.solve_seconds += seconds_since(t0) - inner_setup;
        r.prepare_seconds += inner_setup;
        sc.solved += W;
        if (static_cast<int>(out.size()) != W)
          throw Error(fmt::format("compare: method '{}' returned {} frames for {}", r.spec.label, out.size(), W));
        MetricsAccumulator one(parents);
        for (int f = 0; f < W; ++f) {
          if (!include[f]) continue;
          const auto& p = out[f];
          if (!p.valid) {
            ++sc.invalid;
            continue;
          }
          shard_frame_truth(s, f, jg, rg, mg);
          for (int j = 0; j < J; ++j) rp[j] = p.joint_rotations[j].toRotationMatrix();
          const std::uint8_t* v = &ci.visible[static_cast<size_t>(f) * K];
          one.add_frame(p.joints.data(), jg.data(), rp.data(), rg.data(), p.markers.data(), mg.data(), v, K);
          sc.buckets[frame_bucket(ci.frame_occluded_fraction(f))].add_frame(
              p.joints.data(), jg.data(), rp.data(), rg.data(), p.markers.data(), mg.data(), v, K);
        }
        sc.all.merge(one);
        Json ps = one.result().to_json();
        ps["file"] = e.file;
        sc.per_shard.push_back(ps);
        line += fmt::format(" {} {:.2f} cm", r.spec.label, one.result().jpe_cm);
      }
      if (o.log) o.log(line);
    }
  }

  Json conditions_json = Json::array();
  for (size_t c = 0; c < conds.size(); ++c) {
    const auto& t = totals[c];
    conditions_json.push_back(Json{{"name", condition_name(conds[c])},
                                   {"description", condition_description(conds[c])},
                                   {"frames", t.frames},
                                   {"excluded_frames", t.excluded},
                                   {"occluded_fraction", t.samples ? static_cast<double>(t.hidden) / t.samples : 0.0},
                                   {"redrawn", conds[c] != ConditionKind::RayRandom}});
  }
  Json methods_json = Json::array();
  for (auto& r : runs) {
    Json m{{"label", r.spec.label},
           {"kind", r.spec.kind},
           {"arg", r.spec.arg},
           {"group", r.kind->group},
           {"sequential", r.kind->sequential},
           {"description", r.kind->description},
           {"info", r.method->info()},
           {"load_seconds", r.load_seconds},
           {"setup_seconds", r.prepare_seconds}};
    double secs = 0;
    std::int64_t solved = 0;
    Json per = Json::object();
    for (size_t c = 0; c < conds.size(); ++c) {
      const Score& sc = r.scores[c];
      Json j = sc.all.result().to_json();
      j["invalid_frames"] = sc.invalid;
      j["solve_seconds"] = sc.solve_seconds;
      j["frames_per_second"] = sc.solve_seconds > 0 ? sc.solved / sc.solve_seconds : 0.0;
      j["buckets"] = bucket_json(sc.buckets);
      j["per_shard"] = sc.per_shard;
      per[condition_name(conds[c])] = j;
      secs += sc.solve_seconds;
      solved += sc.solved;
    }
    m["conditions"] = per;
    m["solve_seconds"] = secs;
    m["frames_solved"] = solved;
    m["frames_per_second"] = secs > 0 ? solved / secs : 0.0;
    methods_json.push_back(m);
  }
  const ConditionKind fig =
      std::find(conds.begin(), conds.end(), o.figure_condition) != conds.end() ? o.figure_condition : conds.front();
  Json cond_opts{{"seed", o.condition.seed},
                 {"seed_rule", "corrupt_markers seed = condition_seed(seed, shard file name, condition)"}};
  return Json{{"format", "openmocap-compare"},
              {"version", 1},
              {"command", o.command},
              {"split", o.split},
              {"datasets", datasets},
              {"selection",
               Json{{"rule", "shards of the split in manifest order (folders in --data order); with max_shards, "
                             "index i * n / max_shards; window [0, max_frames) of each (all frames when 0)"},
                    {"split_shards", static_cast<int>(n_all)},
                    {"max_shards", o.max_shards},
                    {"max_frames", o.max_frames},
                    {"shards", shards_json}}},
              {"condition_options", cond_opts},
              {"conditions", conditions_json},
              {"figure_condition", condition_name(fig)},
              {"bucket_names", frame_bucket_names()},
              {"machine", Json{{"description", machine_description()}, {"threads", 1}}},
              {"methods", methods_json},
              {"seconds", seconds_since(t_start)}};
}

}  // namespace omc
