// openmocap solve: a take (C3D, TRC, SFU text, npz shard / marker npz) ->
// the solved skeleton. `--out-dir DIR` runs the real-take workflow (BVH,
// JSON, filled C3D, glTF, QA report; take/take_pipeline.hpp); `--out X.bvh`
// writes the BVH and the JSON or npz data only.
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "openmocap/body/body.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/take/exports.hpp"
#include "openmocap/take/take_pipeline.hpp"

namespace omc::cli {

Runner register_solve(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "solve", "Solve a marker take (C3D, TRC, SFU text, npz) into a skeleton: BVH, JSON, filled C3D, glTF, QA report");
  static std::string input, model, out, out_dir, data_out, label_map, units = "auto", up = "auto", bvh_up = "y",
                                                                      bvh_units = "cm", formats = "bvh,json,c3d,gltf,qa";
  static std::string mesh = "none", makehuman_dir;
  static double min_matched = 0.5, spike_mm = 50, swap_mm = 30;
  static int batch = 256, first = 0, frames = -1;
  sub->add_option("input", input, "Input take: .c3d, .trc, SFU .txt, or .npz (dataset shard or markers)")->required();
  sub->add_option("--model", model, "Model folder (default: models/default of the repository)");
  auto* o_out = sub->add_option("--out", out, "Output BVH file (BVH + data only)");
  auto* o_dir = sub->add_option("--out-dir", out_dir,
                                "Output folder: <name>.bvh, .json, _filled.c3d, .gltf, _qa.html, _qa.json");
  o_out->excludes(o_dir);
  sub->add_option("--data-out", data_out, "With --out: solved data .json or .npz (default: --out with .json)")
      ->needs(o_out);
  sub->add_option("--label-map", label_map, "Layout map file (JSON: layout, map, ignore)");
  sub->add_option("--units", units, "Units of the file's numbers: auto, m, dm, cm, mm, in")
      ->check(CLI::IsMember({"auto", "m", "dm", "cm", "mm", "in"}));
  sub->add_option("--up", up, "Up axis of the take: auto, x, y, z, -x, -y, -z")
      ->check(CLI::IsMember({"auto", "x", "y", "z", "-x", "-y", "-z"}));
  sub->add_option("--bvh-up", bvh_up, "Up axis of the BVH: y (default, Blender) or z")->check(CLI::IsMember({"y", "z"}));
  sub->add_option("--bvh-units", bvh_units, "Units of the BVH: cm (default), m, mm, in")
      ->check(CLI::IsMember({"cm", "m", "mm", "in"}));
  sub->add_option("--first", first, "First frame to solve (0-based)")->check(CLI::NonNegativeNumber);
  sub->add_option("--frames", frames, "Number of frames to solve (default: to the end)")->check(CLI::PositiveNumber);
  sub->add_option("--formats", formats, "With --out-dir: bvh,json,c3d,gltf,glb,qa (default: all but glb)");
  sub->add_option("--spike-mm", spike_mm, "QA: a visible marker this far from its reconstruction is a spike")
      ->check(CLI::PositiveNumber);
  sub->add_option("--swap-mm", swap_mm, "QA: swap when each marker is this close to the other's reconstruction")
      ->check(CLI::PositiveNumber);
  sub->add_option("--min-matched", min_matched, "Fraction of the model's markers the take must have")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--batch", batch, "Frames per network batch")->check(CLI::PositiveNumber);
  static bool mirror_average = false;
  sub->add_flag("--mirror-average", mirror_average,
                "Also solve each frame's left/right mirror image and average the two solutions (about 2x the time)");
  static std::string mirror_rotation = "card";
  add_mirror_rotation_option(sub, mirror_rotation);
  static bool no_segment_refine = false;
  sub->add_flag("--no-segment-refine", no_segment_refine,
                "Keep the rotation net's rotations (skip the model card's segment refinement)");
  sub->add_option("--mesh", mesh,
                  "Skinned body mesh in the glTF/glb and the JSON (for `openmocap view`): none (default), procedural, "
                  "makehuman")
      ->check(CLI::IsMember({"none", "procedural", "makehuman"}));
  sub->add_option("--makehuman", makehuman_dir, "MakeHuman assets folder for --mesh makehuman (default: shared data)");
  return [] {
    namespace fs = std::filesystem;
    if (out.empty() && out_dir.empty()) throw Error("solve: give --out-dir DIR (all outputs) or --out FILE.bvh");
    const fs::path dir = model.empty() ? default_model_dir() : fs::path(model);
    if (!fs::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "solve: no solver model here (model.json + model.npz); pass --model");
    // The body first: missing MakeHuman assets fail before any solving.
    const std::shared_ptr<const BodyInstance> body = mesh_body(mesh, makehuman_dir, "solve");
    const SolverModel m = SolverModel::load(dir);
    TakeRunOptions o;
    o.solve.mirror_average = mirror_average;
    o.solve.mirror_rotation = parse_mirror_rotation(mirror_rotation);
    o.solve.segment_refine = !no_segment_refine;
    o.gltf.body = body;
    o.input = input;
    o.read.min_matched_fraction = min_matched;
    o.label_map = label_map;
    o.frame.units = units;
    o.frame.up = up;
    o.first = first;
    o.frames = frames;
    o.batch = batch;
    o.bvh.up = bvh_up;
    o.bvh.units = bvh_units;
    o.qa.spike_m = spike_mm / 1000.0;
    o.qa.swap_near_m = swap_mm / 1000.0;
    if (!out_dir.empty()) {
      o.out_dir = out_dir;
      o.formats = parse_take_formats(formats);
    } else {
      // --out X.bvh: the BVH here, the data beside it.
      const fs::path bvh = out;
      o.out_dir = bvh.has_parent_path() ? bvh.parent_path() : fs::path(".");
      o.name = bvh.stem().string();
      o.formats = {"bvh"};
      if (data_out.empty() || fs::path(data_out).extension() != ".npz") o.formats.insert("json");
    }
    const TakeRunResult r = run_take(m, o);
    const Take& take = r.take;
    const TakeSolution& s = r.solution;
    std::vector<fs::path> written = r.written;
    if (!out_dir.empty()) {
    } else {
      // Rename to exactly what was asked for.
      const fs::path bvh = out;
      if (r.written[0] != bvh) fs::rename(r.written[0], bvh);
      written = {bvh};
      if (!data_out.empty()) {
        const fs::path data = data_out;
        if (data.has_parent_path()) fs::create_directories(data.parent_path());
        if (data.extension() == ".npz")
          write_npz(data, solution_npz(m, take, s));
        else
          fs::rename(o.out_dir / (o.name + ".json"), data);
        written.push_back(data);
      } else {
        written.push_back(fs::path(bvh).replace_extension(".json"));
      }
    }
    std::int64_t vis = 0;
    for (auto v : take.visible) vis += v;
    std::cout << fmt::format("solved {} ({} frames{}, {} markers of {} matched, {:.2f} % of samples visible) in "
                             "{:.2f} s ({:.0f} frames/s)\n",
                             input, s.frames, first > 0 || frames > 0 ? fmt::format(" from frame {}", first) : "",
                             take.labels.matched(), m.num_markers(),
                             take.visible.empty() ? 0.0 : 100.0 * double(vis) / double(take.visible.size()), s.seconds,
                             s.seconds > 0 ? s.frames / s.seconds : 0.0);
    std::cout << fmt::format("  units: {}; up: {} ({})\n", r.frame.units_reason, r.frame.up, r.frame.up_reason);
    for (const auto& n : r.notes) std::cout << "  " << n << "\n";
    const Json metrics = solution_metrics(m, take, s);
    if (!metrics.empty() && metrics["jpe_cm"].is_number())
      std::cout << fmt::format("  against the shard's ground truth: JPE {:.2f} cm, JOE {:.2f} deg\n",
                               metrics["jpe_cm"].get<double>(),
                               metrics["joe_deg"].is_number() ? metrics["joe_deg"].get<double>() : NAN);
    if (!out_dir.empty()) std::cout << qa_summary(r.qa);
    std::cout << "  wrote";
    for (size_t i = 0; i < written.size(); ++i) std::cout << (i ? ", " : " ") << written[i].string();
    std::cout << "\n";
    return 0;
  };
}

}  // namespace omc::cli
