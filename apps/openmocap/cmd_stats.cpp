// openmocap stats INPUT... [--json FILE] [--plot FILE] [--reference STATS.json]:
// occlusion statistics (per-marker occlusion probability, gap lengths) of C3D
// takes, SFU text exports, npz shards or folders of those, merged over all
// inputs; optionally the KL divergence against a reference statistics JSON.
#include <fmt/format.h>

#include <iostream>
#include <optional>

#include "commands.hpp"
#include "openmocap/capture/occlusion_stats.hpp"
#include "openmocap/capture/stats_plot.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/progress.hpp"

namespace omc::cli {

Runner register_stats(CLI::App& app) {
  auto* sub = app.add_subcommand("stats", "Occlusion statistics (per-marker probability, gap lengths) of takes or shards");
  static std::vector<std::string> inputs;
  static std::string json_out, plot_out, reference, label = "input", reference_label = "reference";
  static double epsilon = KlOptions{}.epsilon;
  sub->add_option("INPUT", inputs, "C3D, SFU .txt, npz shards, or folders of those")->required();
  sub->add_option("--json", json_out, "Write the statistics as JSON ('-' for stdout)");
  sub->add_option("--plot", plot_out, "Write an SVG plot (per-marker probability, gap-length histogram)");
  sub->add_option("--reference", reference, "Statistics JSON (from --json) to compare against: KL(input||reference)");
  sub->add_option("--label", label, "Legend label of the inputs in the plot");
  sub->add_option("--reference-label", reference_label, "Legend label of the reference in the plot");
  sub->add_option("--epsilon", epsilon, "Additive smoothing of the KL distributions")->check(CLI::PositiveNumber);
  return [] {
    std::vector<std::filesystem::path> paths(inputs.begin(), inputs.end());
    auto files = collect_stats_inputs(paths);
    OcclusionStats all;
    {
      ProgressOptions po;
      po.label = "stats";
      po.unit = "files";
      ProgressBar bar(static_cast<std::int64_t>(files.size()), po);
      for (const auto& f : files) {
        merge(all, stats_from_file(f));
        bar.advance();
      }
    }
    Json j = to_json(all);
    std::optional<OcclusionStats> ref;
    if (!reference.empty()) {
      ref = from_json(load_json(reference), reference);
      KlOptions ko;
      ko.epsilon = epsilon;
      KlResult kl = kl_divergence(all, *ref, ko);
      j["kl"] = {{"reference", reference},
                 {"markers", kl.markers},
                 {"gaps", kl.gaps},
                 {"combined", kl.combined},
                 {"epsilon", ko.epsilon},
                 {"matched_markers", kl.matched_markers},
                 {"unmatched_input", kl.unmatched_p},
                 {"unmatched_reference", kl.unmatched_q}};
    }
    if (json_out == "-") {
      std::cout << j.dump(2) << "\n";
    } else {
      fmt::print("{} file(s), {} take(s), {} frames, {} markers\n", files.size(), all.takes, all.frames,
                 all.markers.size());
      fmt::print("  missing fraction   {:.4f} ({} of {} samples)\n", all.missing_fraction(), all.missing_samples(),
                 all.samples());
      fmt::print("  gaps               {} (mean {:.2f} frames)\n", all.gap_count(), all.mean_gap_frames());
      auto bins = all.binned_gaps();
      fmt::print("  gap buckets        1:{} 2-5:{} 6-10:{} 11-30:{} 31-120:{} >120:{}\n", bins[0], bins[1], bins[2],
                 bins[3], bins[4], bins[5]);
      if (all.gap_filled_samples) fmt::print("  gap-filled samples {} (visible, residual 0)\n", all.gap_filled_samples);
      if (j.contains("kl"))
        fmt::print("  KL(input||ref)     markers {:.4f}, gaps {:.4f}, combined {:.4f} ({} markers matched)\n",
                   j["kl"]["markers"].get<double>(), j["kl"]["gaps"].get<double>(), j["kl"]["combined"].get<double>(),
                   j["kl"]["matched_markers"].get<int>());
      if (!json_out.empty()) save_json(json_out, j);
    }
    if (!plot_out.empty()) {
      std::vector<StatsSeries> series{{label, &all}};
      if (ref) series.push_back({reference_label, &*ref});
      write_stats_svg(plot_out, series);
    }
    return 0;
  };
}

}  // namespace omc::cli
