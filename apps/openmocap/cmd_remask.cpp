// openmocap remask --data IN --out OUT --mode random-only|real-gaps
// [--gaps TAKE]: a dataset with the same motions, bodies and clean markers
// but another occlusion model (dataset/remask.hpp), for the paper's Table 3
// (train on random-only occlusion, test on real occlusion).
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/dataset/remask.hpp"

namespace omc::cli {

Runner register_remask(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "remask", "Derive a dataset with another occlusion: random-only (no ray tracing) or a real take's gaps");
  static std::string in, out, mode = "random-only", json_out;
  static std::vector<std::string> gaps;
  static bool keep_filled = false;
  static std::vector<std::string> splits;
  static double occlusion_sigma = -1, shift_sigma = -1;
  static std::uint64_t seed = 0;
  static bool seed_given = false, progress = true;
  sub->add_option("--data", in, "Source dataset folder (manifest.json)")->required();
  sub->add_option("--out", out, "Folder for the derived shards and manifest.json")->required();
  sub->add_option("--mode", mode, "random-only (default) or real-gaps")
      ->check(CLI::IsMember({"random-only", "real-gaps"}));
  sub->add_option("--gaps", gaps, "real-gaps: the takes (C3D, TRC or SFU .txt) whose gap masks are applied (one per shard)")
      ->expected(1, -1);
  sub->add_flag("--filled-visible", keep_filled, "real-gaps: gap-filled C3D samples (residual 0) count as seen");
  sub->add_option("--splits", splits, "Splits to write (default: train val test)")->expected(1, 3);
  sub->add_option("--occlusion-sigma", occlusion_sigma,
                  "Random occlusion sigma (default: the source's for random-only, 0 for real-gaps)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--shift-sigma", shift_sigma, "Shift noise sigma (default: the source's)")->check(CLI::NonNegativeNumber);
  sub->add_option("--seed", seed, "Seed of the draws (default: the source's settings.seed)")
      ->each([](const std::string&) { seed_given = true; });
  sub->add_option("--json", json_out, "Write the summary JSON here ('-' for stdout)");
  sub->add_flag("!--no-progress", progress, "No progress bar");
  return [] {
    const Json manifest = load_json(std::filesystem::path(in) / "manifest.json");
    RemaskOptions o;
    o.mode = mode == "real-gaps" ? RemaskOptions::Mode::RealGaps : RemaskOptions::Mode::RandomOnly;
    o.corruption = corruption_from_manifest(manifest);
    if (o.mode == RemaskOptions::Mode::RealGaps) o.corruption.occlusion_sigma = 0;
    if (occlusion_sigma >= 0) o.corruption.occlusion_sigma = occlusion_sigma;
    if (shift_sigma >= 0) o.corruption.shift_sigma = shift_sigma;
    const Json& settings = manifest.contains("settings") ? manifest["settings"] : Json::object();
    o.seed = seed_given ? seed
                        : (settings.contains("seed") && settings["seed"].is_number_unsigned()
                               ? settings["seed"].get<std::uint64_t>()
                               : 1);
    if (!splits.empty()) o.splits = splits;
    o.progress = progress;
    std::vector<RealGapMask> masks;
    if (o.mode == RemaskOptions::Mode::RealGaps) {
      if (gaps.empty()) throw Error("remask --mode real-gaps: give the takes with --gaps TAKE...");
      const ShardReader reader(in);
      if (reader.size() == 0) throw Error::in_file(in, "remask: the dataset has no shard");
      const std::vector<std::string> names = reader.load(0).marker_names;
      for (const auto& take : gaps) {
        masks.push_back(read_real_gap_mask(take, names, !keep_filled));
        const RealGapMask& m = masks.back();
        std::cerr << fmt::format("remask: gaps of {}: {} frames at {} Hz, {:.2f} % of the samples occluded{}\n", take,
                                 m.frames, m.fps, 100 * m.occluded_fraction(),
                                 m.missing.empty() ? "" : fmt::format(" ({} markers not in the take, kept visible)",
                                                                      m.missing.size()));
      }
      for (const auto& m : masks) o.gaps.push_back(&m);
    } else if (!gaps.empty()) {
      throw Error("remask: --gaps goes with --mode real-gaps");
    }
    const Json summary = remask_dataset(in, out, o);
    if (json_out == "-") {
      std::cout << summary.dump(2) << "\n";
    } else {
      std::cout << fmt::format("remask {}: {} shards, {} frames, occluded {:.1f} % -> {:.1f} %, written to {}\n",
                               summary["mode"].get<std::string>(), summary["shards"].get<int>(),
                               summary["frames"].get<std::int64_t>(),
                               100 * summary["occluded_fraction_before"].get<double>(),
                               100 * summary["occluded_fraction_after"].get<double>(), out);
      if (!json_out.empty()) save_json(json_out, summary);
    }
    return 0;
  };
}

}  // namespace omc::cli
