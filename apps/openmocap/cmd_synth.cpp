// openmocap synth --motions PATH... --out DIR [...]: the CMU-Occlu generator
// (dataset/synth.hpp): one npz shard per motion x body shape, manifest.json
// with the splits, a summary (frames, occlusion, gaps, frames/s).
#include <fmt/format.h>

#include <charconv>
#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/dataset/synth.hpp"

namespace omc::cli {

namespace {

void parse_shard(const std::string& text, int& index, int& count) {
  const auto slash = text.find('/');
  auto num = [&](std::string_view s, int& v) {
    auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
  };
  if (slash == std::string::npos || !num(std::string_view(text).substr(0, slash), index) ||
      !num(std::string_view(text).substr(slash + 1), count) || count < 1 || index < 0 || index >= count)
    throw Error("synth: --shard '" + text + "' is not i/N with 0 <= i < N (e.g. 0/4)");
}

}  // namespace

Runner register_synth(CLI::App& app) {
  auto* sub = app.add_subcommand("synth", "Generate a CMU-Occlu style dataset: ray-traced occlusion on skinned bodies");
  static std::vector<std::string> motions;
  static std::string out, body = "makehuman", assets, layout = "cmu41", rig = "sparse4", raycaster, json_out, shard,
                          reference;
  static int shapes = 1, max_frames = 0;
  static std::uint64_t seed = 0;
  static double jitter = SynthOptions{}.jitter_m, gap_fraction = 0.0, gap_mean = 30.0, pose_jitter = 0.0;
  static double occlusion_sigma = CorruptionOptions{}.occlusion_sigma, shift_sigma = CorruptionOptions{}.shift_sigma;
  static double val_fraction = SplitOptions{}.val_fraction, test_fraction = SplitOptions{}.test_fraction;
  static int min_cameras = VisibilityOptions{}.min_cameras;
  sub->add_option("--motions", motions, "BVH or AMC files (AMC: SS.asf beside SS_TT.amc), or folders of them")
      ->required();
  sub->add_option("--out", out, "Output folder (shards, manifest.json, summary-i-of-N.json)")->required();
  sub->add_option("--body", body, "Body model: makehuman or procedural")->check(CLI::IsMember({"makehuman", "procedural"}));
  sub->add_option("--assets", assets, "MakeHuman assets folder (default ../shared/data/body/makehuman)");
  sub->add_option("--layout", layout, "Marker layout: cmu41, sfu53 or a layout JSON");
  sub->add_option("--rig", rig, "Camera rig preset (ring8, ring12, ring16, sparse4 (default), sparse6) or rig JSON");
  sub->add_option("--raycaster", raycaster, "embree or mt (Moller-Trumbore brute force); default embree when built");
  sub->add_option("--shapes", shapes, "Body shapes per split (= bodies per motion)")->check(CLI::PositiveNumber);
  sub->add_option("--seed", seed, "Seed of shapes, placement jitter and corruption");
  sub->add_option("--max-frames", max_frames, "Capture frames per take (0 = all)")->check(CLI::NonNegativeNumber);
  sub->add_option("--json", json_out, "Write the summary JSON here ('-' for stdout)");
  sub->add_option("--shard", shard, "i/N: write only the shards with index % N == i");
  sub->add_option("--reference", reference, "Occlusion statistics JSON (openmocap stats --json): report KL");
  sub->add_option("--jitter", jitter, "Marker placement jitter (m, per body)")->check(CLI::NonNegativeNumber);
  sub->add_option("--pose-jitter", pose_jitter,
                  "New poses for the train split: each moving joint turned by a smooth random offset of this "
                  "standard deviation per axis (deg; 0 = off; val/test keep the captured motion)")
      ->check(CLI::Range(0.0, 90.0));
  sub->add_option("--occlusion-sigma", occlusion_sigma, "Random occlusion sigma (0 = off)")->check(CLI::NonNegativeNumber);
  sub->add_option("--shift-sigma", shift_sigma, "Shift noise sigma (0 = off)")->check(CLI::NonNegativeNumber);
  sub->add_option("--gap-fraction", gap_fraction, "Extra long random gaps: fraction of frames (0 = off)")
      ->check(CLI::Range(0.0, 0.95));
  sub->add_option("--gap-mean", gap_mean, "Mean length (frames) of the extra gaps (geometric)")->check(CLI::Range(1.0, 1e6));
  sub->add_option("--min-cameras", min_cameras, "Cameras needed to see a marker")->check(CLI::PositiveNumber);
  sub->add_option("--val-fraction", val_fraction, "Fraction of takes in val");
  sub->add_option("--test-fraction", test_fraction, "Fraction of takes in test");
  return [] {
    SynthOptions o;
    for (const auto& m : motions) o.motions.emplace_back(m);
    o.out = out;
    o.body = body == "procedural" ? BodyKind::Procedural : BodyKind::MakeHuman;
    if (!assets.empty()) {
      std::filesystem::path a = assets;
      o.assets = (!makehuman_available(a) && makehuman_available(a / "makehuman")) ? a / "makehuman" : a;
      if (o.body == BodyKind::MakeHuman && !makehuman_available(o.assets))
        throw Error::in_file(assets, "synth: no MakeHuman assets in this folder (--assets)");
    }
    o.layout = layout;
    o.rig = rig;
    if (!raycaster.empty()) o.raycaster = parse_raycaster_kind(raycaster);
    o.shapes = shapes;
    o.seed = seed;
    o.max_frames = max_frames;
    if (!shard.empty()) parse_shard(shard, o.shard_index, o.shard_count);
    o.splits.val_fraction = val_fraction;
    o.splits.test_fraction = test_fraction;
    o.jitter_m = jitter;
    o.pose_jitter.amplitude_deg = pose_jitter;
    o.corruption.occlusion_sigma = occlusion_sigma;
    o.corruption.shift_sigma = shift_sigma;
    o.corruption.gap_fraction = gap_fraction;
    if (gap_fraction > 0) o.corruption.gap_lengths = GapLengthDistribution::geometric(gap_mean);
    o.visibility.min_cameras = min_cameras;
    if (!reference.empty()) o.reference = from_json(load_json(reference), reference);
    const SynthSummary s = run_synth(o);
    const Json j = s.to_json();
    if (json_out == "-") {
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << s.text();
      if (!json_out.empty()) save_json(json_out, j);
    }
    return 0;
  };
}

}  // namespace omc::cli
