// Remasked datasets. See include/openmocap/dataset/remask.hpp and
// docs/FORMATS.md ("## Remasked datasets").
#include "openmocap/dataset/remask.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <optional>

#include "openmocap/core/error.hpp"
#include "openmocap/core/parallel.hpp"
#include "openmocap/core/progress.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/dataset/manifest.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/sfu_text.hpp"
#include "openmocap/io/trc.hpp"
#include "openmocap/markers/label_map.hpp"

namespace omc {

double RealGapMask::occluded_fraction() const {
  if (visible.empty()) return 0.0;
  const auto seen = std::count(visible.begin(), visible.end(), std::uint8_t{1});
  return 1.0 - static_cast<double>(seen) / static_cast<double>(visible.size());
}

RealGapMask read_real_gap_mask(const std::filesystem::path& take, const std::vector<std::string>& markers,
                               bool filled_are_gaps) {
  const std::string ext = to_lower(take.extension().string());
  MarkerSequence seq;
  if (ext == ".c3d")
    seq = read_c3d_markers(take);
  else if (ext == ".trc")
    seq = read_trc(take);
  else if (ext == ".txt")
    seq = read_sfu_text(take);
  else
    throw Error::in_file(take.string(), "real gaps: expected a .c3d, .trc or SFU .txt take");
  if (seq.frames <= 0) throw Error::in_file(take.string(), "real gaps: the take has no frame");
  if (!(seq.fps > 0) || !std::isfinite(seq.fps))
    throw Error::in_file(take.string(), fmt::format("real gaps: frame rate {} Hz is not positive", seq.fps));
  LabelMapOptions lo;
  lo.source = take.string();
  const LabelMap map = map_labels(seq.labels, markers, lo);
  const int K = static_cast<int>(markers.size());
  if (2 * map.matched() < K)
    throw Error::in_file(take.string(), fmt::format("real gaps: only {} of the dataset's {} markers are in the take "
                                                    "(missing: {})",
                                                    map.matched(), K, fmt::join(map.missing, ", ")));
  RealGapMask g;
  g.source = take.string();
  g.fps = seq.fps;
  g.frames = seq.frames;
  g.markers = markers;
  g.missing = map.missing;
  g.visible.assign(static_cast<std::size_t>(seq.frames) * K, 1);
  const std::size_t L = seq.labels.size();
  const bool residuals = filled_are_gaps && seq.residual.size() == seq.visible.size();
  for (int f = 0; f < seq.frames; ++f)
    for (int k = 0; k < K; ++k)
      if (const int i = map.input_of_model[k]; i >= 0) {
        const std::size_t at = f * L + i;
        g.visible[static_cast<std::size_t>(f) * K + k] = seq.visible[at] && !(residuals && seq.residual[at] == 0.0f);
      }
  return g;
}

const char* remask_mode_name(RemaskOptions::Mode mode) {
  return mode == RemaskOptions::Mode::RandomOnly ? "random-only" : "real-gaps";
}

Shard remask_shard(const Shard& shard, const RemaskOptions& o, const std::string& name) {
  const int F = shard.frames, K = shard.markers;
  const std::size_t n = static_cast<std::size_t>(F) * K;
  std::vector<std::uint8_t> structured;  // RealGaps: 1 = seen in the real take
  const std::string* gaps_source = nullptr;
  if (o.mode == RemaskOptions::Mode::RealGaps) {
    if (o.gaps.empty()) throw Error("remask: real-gaps mode needs a gap mask (a take)");
    // A per-shard take and start time, then the take's frame nearest in time (cyclic).
    std::mt19937_64 rng(stable_hash(name, o.seed ^ 0x9e3779b97f4a7c15ULL));
    const RealGapMask& g = *o.gaps[static_cast<std::size_t>(uniform01(rng) * o.gaps.size()) % o.gaps.size()];
    if (g.markers != shard.marker_names)
      throw Error::in_file(name, fmt::format("remask: the shard's markers are not those of the gap mask of {}",
                                             g.source));
    gaps_source = &g.source;
    const double start_s = uniform01(rng) * g.frames / g.fps;
    const double fps = shard.fps > 0 ? shard.fps : g.fps;
    structured.resize(n);
    for (int f = 0; f < F; ++f) {
      const auto tf = static_cast<std::int64_t>(std::llround((start_s + f / fps) * g.fps)) % g.frames;
      std::copy_n(g.visible.begin() + tf * K, K, structured.begin() + static_cast<std::size_t>(f) * K);
    }
  }
  std::vector<Eigen::Vector3f> clean(n);
  for (std::size_t i = 0; i < n; ++i) clean[i] = Eigen::Vector3f(shard.M[i * 3], shard.M[i * 3 + 1], shard.M[i * 3 + 2]);
  CorruptionOptions co = o.corruption;
  co.seed = stable_hash(name, o.seed);  // as synth seeds a shard: RandomOnly repeats its random-only draw
  const CorruptionResult cr = corrupt_markers(F, K, clean.data(), structured.empty() ? nullptr : structured.data(), co);
  Shard out = shard;
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) out.M1[i * 3 + a] = cr.positions[i][a];
    out.visible[i] = cr.visible[i];
    out.shifted[i] = cr.shifted[i];
    out.ray_occluded[i] = structured.empty() ? 0 : (structured[i] ? 0 : 1);
  }
  out.meta["remask"] = {{"mode", remask_mode_name(o.mode)}, {"seed", o.seed}};
  if (gaps_source) out.meta["remask"]["gaps"] = *gaps_source;
  return out;
}

CorruptionOptions corruption_from_manifest(const Json& manifest) {
  CorruptionOptions c;
  const Json* s = manifest.contains("settings") ? &manifest["settings"] : nullptr;
  if (!s || !s->contains("corruption") || !(*s)["corruption"].is_object()) return c;
  const Json& j = (*s)["corruption"];
  auto num = [&](const char* key, double fallback) {
    return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
  };
  c.occlusion_sigma = num("occlusion_sigma", c.occlusion_sigma);
  c.shift_sigma = num("shift_sigma", c.shift_sigma);
  c.clip_sigmas = num("clip_sigmas", c.clip_sigmas);
  c.shift_beta_m = num("shift_beta_m", c.shift_beta_m);
  c.gap_fraction = num("gap_fraction", 0.0);
  if (c.gap_fraction > 0) c.gap_lengths = GapLengthDistribution::geometric(std::max(1.0, num("gap_mean_frames", 1.0)));
  return c;
}

Json remask_dataset(const std::filesystem::path& in, const std::filesystem::path& out, const RemaskOptions& o) {
  namespace fs = std::filesystem;
  if (fs::exists(out) && fs::equivalent(in, out))
    throw Error::in_file(out.string(), "remask: the output folder is the input dataset (pick another --out)");
  const ShardReader reader(in);
  std::vector<int> todo;
  for (const auto& split : o.splits) {
    if (split != "train" && split != "val" && split != "test")
      throw Error(fmt::format("remask: unknown split '{}' (expected train, val or test)", split));
    for (int i : reader.split(split)) todo.push_back(i);
  }
  std::sort(todo.begin(), todo.end());
  if (todo.empty())
    throw Error::in_file(in.string(), fmt::format("remask: no shard in the splits {}", fmt::join(o.splits, ", ")));
  fs::create_directories(out);

  std::atomic<std::int64_t> frames{0}, hidden_before{0}, hidden_after{0}, samples{0};
  std::optional<ProgressBar> bar;
  if (o.progress) {
    ProgressOptions po;
    po.label = "remask";
    po.unit = "shards";
    bar.emplace(static_cast<std::int64_t>(todo.size()), po);
  }
  parallel_for_blocks(static_cast<std::int64_t>(todo.size()), 1, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t t = b; t < e; ++t) {
      const ShardEntry& entry = reader.entries()[todo[t]];
      const Shard s = reader.load(todo[t]);
      const Shard r = remask_shard(s, o, entry.file);
      write_shard(out / entry.file, r);
      const auto count0 = [](const std::vector<std::uint8_t>& v) {
        return static_cast<std::int64_t>(std::count(v.begin(), v.end(), std::uint8_t{0}));
      };
      frames += s.frames;
      samples += static_cast<std::int64_t>(s.visible.size());
      hidden_before += count0(s.visible);
      hidden_after += count0(r.visible);
      if (bar) bar->advance();
    }
  });
  if (bar) bar->finish();

  Json manifest = reader.manifest();
  Json kept = Json::array();
  for (int i : todo) kept.push_back(manifest["shards"][i]);
  manifest["shards"] = kept;
  const CorruptionOptions& c = o.corruption;
  manifest["settings"]["corruption"] = {{"occlusion_sigma", c.occlusion_sigma},
                                        {"shift_sigma", c.shift_sigma},
                                        {"clip_sigmas", c.clip_sigmas},
                                        {"shift_beta_m", c.shift_beta_m},
                                        {"gap_fraction", c.gap_fraction},
                                        {"gap_mean_frames", c.gap_lengths.empty() ? 0.0 : c.gap_lengths.mean()}};
  Json remask = {{"mode", remask_mode_name(o.mode)},
                 {"source", fs::absolute(in).lexically_normal().string()},
                 {"seed", o.seed},
                 {"splits", o.splits}};
  if (!o.gaps.empty()) {
    remask["gaps"] = Json::array();
    for (const RealGapMask* g : o.gaps)
      remask["gaps"].push_back({{"take", g->source},
                                {"fps", g->fps},
                                {"frames", g->frames},
                                {"occluded_fraction", g->occluded_fraction()},
                                {"missing_markers", g->missing}});
  }
  manifest["settings"]["remask"] = remask;
  save_json(out / "manifest.json", manifest);
  const double S = std::max<std::int64_t>(1, samples.load());
  return {{"shards", todo.size()},
          {"frames", frames.load()},
          {"occluded_fraction_before", static_cast<double>(hidden_before.load()) / S},
          {"occluded_fraction_after", static_cast<double>(hidden_after.load()) / S},
          {"mode", remask_mode_name(o.mode)},
          {"out", out.string()}};
}

}  // namespace omc
