// openmocap layouts --motions ... --reference STATS.json --candidates N
// --keep K --out DIR: random camera rigs scored by KL(ray-traced occlusion
// statistics || reference), the best K written as rig JSON + ranking.json.
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/progress.hpp"
#include "openmocap/dataset/rig_search.hpp"
#include "openmocap/dataset/synth.hpp"
#include "openmocap/markers/marker_layout.hpp"

namespace omc::cli {

Runner register_layouts(CLI::App& app) {
  auto* sub = app.add_subcommand("layouts", "Search camera rigs: random candidates ranked by KL against real statistics");
  static std::vector<std::string> motions;
  static std::string reference, out, body = "makehuman", assets, layout = "cmu41", raycaster;
  static int candidates = 32, keep = 4, max_frames = 600, min_cams = 4, max_cams = 16;
  static std::uint64_t seed = 0;
  sub->add_option("--motions", motions, "BVH or AMC files, or folders of them")->required();
  sub->add_option("--reference", reference, "Reference occlusion statistics JSON (openmocap stats --json)")->required();
  sub->add_option("--candidates", candidates, "Random rigs to score")->check(CLI::PositiveNumber);
  sub->add_option("--keep", keep, "Best rigs to write")->check(CLI::PositiveNumber);
  sub->add_option("--out", out, "Output folder (rig JSON files + ranking.json)")->required();
  sub->add_option("--body", body, "makehuman or procedural")->check(CLI::IsMember({"makehuman", "procedural"}));
  sub->add_option("--assets", assets, "MakeHuman assets folder");
  sub->add_option("--layout", layout, "Marker layout (cmu41, sfu53 or JSON)");
  sub->add_option("--raycaster", raycaster, "embree or mt");
  sub->add_option("--max-frames", max_frames, "Capture frames per take (0 = all)")->check(CLI::NonNegativeNumber);
  sub->add_option("--seed", seed, "Seed of the candidate rigs");
  sub->add_option("--min-cameras", min_cams, "Fewest cameras of a candidate")->check(CLI::PositiveNumber);
  sub->add_option("--max-cameras", max_cams, "Most cameras of a candidate")->check(CLI::PositiveNumber);
  return [] {
    if (keep > candidates) throw Error(fmt::format("layouts: --keep {} exceeds --candidates {}", keep, candidates));
    if (min_cams > max_cams) throw Error("layouts: --min-cameras exceeds --max-cameras");
    const OcclusionStats ref = from_json(load_json(reference), reference);
    std::vector<std::filesystem::path> inputs(motions.begin(), motions.end());
    const auto files = collect_motion_files(inputs);
    BodyOptions bo;
    if (!assets.empty()) bo.makehuman_dir = assets;
    auto model = make_body(body == "procedural" ? BodyKind::Procedural : BodyKind::MakeHuman, bo);
    auto instance = model->build();
    const MarkerLayout lay = MarkerLayout::builtin(layout);
    const auto markers = attach_markers(*instance, lay);
    std::vector<Motion> retargeted;
    std::int64_t frames = 0;
    for (const auto& f : files) {
      retargeted.push_back(retarget_onto_body(read_capture_motion(f, max_frames), *instance));
      frames += retargeted.back().frames;
    }
    RigSearchOptions so;
    so.candidates = candidates;
    so.seed = seed;
    so.random.min_cameras = min_cams;
    so.random.max_cameras = max_cams;
    if (!raycaster.empty()) so.raycaster = parse_raycaster_kind(raycaster);
    ProgressOptions po;
    po.label = "layouts";
    po.unit = "frames";
    std::vector<RigCandidate> ranked;
    double seconds = 0;
    {
      ProgressBar bar(frames, po);
      ranked = score_random_rigs(*instance, markers, retargeted, ref, so, [&](std::int64_t n) { bar.advance(n); });
      bar.finish();
      seconds = bar.elapsed_seconds();
    }
    std::filesystem::create_directories(out);
    Json ranking = Json::array();
    for (int r = 0; r < static_cast<int>(ranked.size()); ++r) {
      const auto& c = ranked[r];
      Json e = {{"rank", r + 1},
                {"candidate", c.index},
                {"seed", c.seed},
                {"name", c.rig.name()},
                {"cameras", c.rig.size()},
                {"kl", {{"markers", c.kl.markers}, {"gaps", c.kl.gaps}, {"combined", c.kl.combined},
                        {"matched_markers", c.kl.matched_markers}}},
                {"occluded_fraction", c.stats.missing_fraction()},
                {"mean_gap_frames", c.stats.mean_gap_frames()}};
      if (r < keep) {
        const std::string file = fmt::format("rank{:02d}-{}.json", r + 1, c.rig.name());
        c.rig.save(std::filesystem::path(out) / file);
        e["file"] = file;
      }
      ranking.push_back(e);
    }
    Json j = {{"reference", reference},
              {"layout", lay.name()},
              {"body", body},
              {"motions", files.size()},
              {"frames", frames},
              {"candidates", candidates},
              {"keep", keep},
              {"seed", seed},
              {"seconds", seconds},
              {"ranking", ranking}};
    save_json(std::filesystem::path(out) / "ranking.json", j);
    fmt::print("{} candidate rigs on {} motion(s), {} frames, in {:.1f} s\n", candidates, files.size(), frames, seconds);
    for (int r = 0; r < std::min<int>(keep, static_cast<int>(ranked.size())); ++r)
      fmt::print("  #{} {} ({} cameras): KL combined {:.4f} (markers {:.4f}, gaps {:.4f}), occluded {:.4f}\n", r + 1,
                 ranked[r].rig.name(), ranked[r].rig.size(), ranked[r].kl.combined, ranked[r].kl.markers,
                 ranked[r].kl.gaps, ranked[r].stats.missing_fraction());
    return 0;
  };
}

}  // namespace omc::cli
