// openmocap eval: JPE / JOE / marker errors of a solver model over dataset
// shards (Eigen SolverModel; train/evaluation.hpp).
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "torch_missing.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#if OPENMOCAP_HAVE_TORCH
#include "openmocap/baselines/neighbour_fill_net.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/train/baseline_training.hpp"
#include "openmocap/train/evaluation.hpp"
#endif

namespace omc::cli {

Runner register_eval(CLI::App& app) {
  auto* sub = app.add_subcommand("eval", "Score a solver model on dataset shards (JPE, JOE, marker error, buckets)");
#if OPENMOCAP_HAVE_TORCH
  static std::string model, json_out;
  static std::vector<std::string> data;
  static EvalOptions o;
  static bool write_card = false;
  sub->add_option("--model", model, "Model folder (model.npz + model.json); default models/default");
  sub->add_option("--data", data, "Dataset folders (manifest.json each)")->required()->expected(1, -1);
  sub->add_option("--split", o.split, "Split to score")->check(CLI::IsMember({"train", "val", "test", "all"}));
  sub->add_option("--json", json_out, "Write the result JSON here ('-' for stdout)");
  sub->add_option("--max-frames", o.max_frames_per_shard, "Evenly spaced frames per shard (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--write-card", write_card, "Store the result (without per_shard) under metrics.<split> in model.json");
  sub->add_flag("!--no-progress", o.progress, "No progress bar");
  sub->add_flag("--mirror-average", o.mirror_average,
                "Also solve each frame's left/right mirror image and average the two solutions (about 2x the time)");
  static std::string mirror_rotation = "card";
  add_mirror_rotation_option(sub, mirror_rotation);
  static bool no_segment_refine = false;
  sub->add_flag("--no-segment-refine", no_segment_refine,
                "Score the rotation net's rotations (skip the model card's segment refinement)");
  return [] {
    o.segment_refine = !no_segment_refine;
    o.mirror_rotation = parse_mirror_rotation(mirror_rotation);
    const std::filesystem::path dir = model.empty() ? default_model_dir() : std::filesystem::path(model);
    if (!std::filesystem::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "eval: no solver model here (model.json + model.npz); train one with "
                                         "`openmocap train` or pass --model");
    std::vector<std::filesystem::path> dirs(data.begin(), data.end());
    // Dispatches on the card's extra.arch (the solver, a learned baseline,
    // or neighbour-fill: the fill of its card's options, then the network).
    Json r = evaluate_any_model(dir, dirs, o);
    r["model"] = dir.string();
    if (json_out == "-") {
      std::cout << r.dump(2) << "\n";
    } else {
      std::cout << evaluation_text(r);
      if (!json_out.empty()) save_json(json_out, r);
    }
    if (write_card) {
      Json card = load_json(model_card_path(dir));
      Json small = r;
      small.erase("per_shard");
      std::vector<std::string> names;
      for (const auto& d : dirs) names.push_back(std::filesystem::absolute(d).lexically_normal().string());
      small["data"] = names;
      card["metrics"][o.split] = small;
      save_json(model_card_path(dir), card);
    }
    return 0;
  };
#else
  return torch_missing_runner("eval", "train");
#endif
}

}  // namespace omc::cli
