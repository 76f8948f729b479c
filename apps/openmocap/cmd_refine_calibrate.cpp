// openmocap refine-calibrate: choose the segment refinement of a solver
// model (which joints, which prior weight) on a dataset split and store it
// in the model card (train/refine_calibration.hpp).
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "torch_missing.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#if OPENMOCAP_HAVE_TORCH
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/train/refine_calibration.hpp"
#endif

namespace omc::cli {

Runner register_refine_calibrate(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "refine-calibrate",
      "Choose, on validation shards, which joints' rotations are re-fitted to their solved segment points");
#if OPENMOCAP_HAVE_TORCH
  static std::string model, json_out;
  static std::vector<std::string> data;
  static RefineCalibrationOptions o;
  static bool write_card = false;
  sub->add_option("--model", model, "Model folder (model.npz + model.json); default models/default");
  sub->add_option("--data", data, "Dataset folders (manifest.json each)")->required()->expected(1, -1);
  sub->add_option("--split", o.split, "Split to calibrate on (keep the test split unseen)")
      ->check(CLI::IsMember({"train", "val", "test"}));
  sub->add_option("--weights", o.prior_weights, "Candidate prior weights of the network's rotation")
      ->expected(1, -1)
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--max-frames", o.max_frames_per_shard, "Evenly spaced frames per shard (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--fixed-tolerance", o.fixed_tolerance_deg,
                  "Degrees: a joint whose local rotation stays this close to the identity is fixed")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--min-gain", o.min_gain_deg, "Degrees a joint must gain to be refined")
      ->check(CLI::NonNegativeNumber);
  static std::string mirror_rotation = "card";
  add_mirror_rotation_option(sub, mirror_rotation,
                             "; the refinement is calibrated on those rotations, and with --write-card the choice is "
                             "stored as \"mirror_rotation\"");
  sub->add_option("--json", json_out, "Write the report JSON here ('-' for stdout)");
  sub->add_flag("--write-card", write_card, "Store the chosen refinement as \"segment_refine\" in model.json");
  sub->add_flag("!--no-progress", o.progress, "No progress bar");
  return [] {
    const std::filesystem::path dir = model.empty() ? default_model_dir() : std::filesystem::path(model);
    if (!std::filesystem::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "refine-calibrate: no solver model here (model.json + model.npz)");
    const SolverModel m = SolverModel::load(dir);
    o.mirror_rotation = parse_mirror_rotation(mirror_rotation);
    std::vector<std::filesystem::path> dirs(data.begin(), data.end());
    const RefineCalibration r = calibrate_segment_refine(m, dirs, o);
    Json report = r.report;
    report["model"] = dir.string();
    if (json_out == "-") {
      std::cout << report.dump(2) << "\n";
    } else {
      std::cout << refine_calibration_text(report);
      if (!json_out.empty()) save_json(json_out, report);
    }
    if (write_card) {
      Json card = load_json(model_card_path(dir));
      if (r.config.empty())
        card.erase("segment_refine");
      else
        card["segment_refine"] = r.config.to_json();
      Json cal = report;
      cal.erase("joints");
      std::vector<std::string> names;
      for (const auto& d : dirs) names.push_back(std::filesystem::absolute(d).lexically_normal().string());
      cal["data"] = names;
      card["segment_refine_calibration"] = cal;
      if (report.value("mirror_rotation", false))
        card["mirror_rotation"] = true;
      else
        card.erase("mirror_rotation");
      save_json(model_card_path(dir), card);
      std::cout << fmt::format("refine-calibrate: wrote {} refined joints to {}\n", r.config.prior_weights.size(),
                               model_card_path(dir).string());
    }
    return 0;
  };
#else
  return torch_missing_runner("refine-calibrate", "train");
#endif
}

}  // namespace omc::cli
