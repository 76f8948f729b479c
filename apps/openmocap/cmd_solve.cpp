// openmocap solve: a take (npz shard / marker npz, C3D) -> BVH of the solved
// skeleton + JSON or npz data (solver/take_solve.hpp, Eigen SolverModel).
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc::cli {

Runner register_solve(CLI::App& app) {
  auto* sub = app.add_subcommand("solve", "Solve a marker take (npz or C3D) into a skeleton: BVH + JSON/npz data");
  static std::string input, model, out, data_out;
  static double min_matched = 0.5;
  static int batch = 256;
  sub->add_option("input", input, "Input take: .npz (dataset shard or markers) or .c3d")->required();
  sub->add_option("--model", model, "Model folder (default: models/default of the repository)");
  sub->add_option("--out", out, "Output BVH file")->required();
  sub->add_option("--data-out", data_out, "Solved data: .json or .npz (default: --out with extension .json)");
  sub->add_option("--min-matched", min_matched, "Fraction of the model's markers the take must have")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--batch", batch, "Frames per network batch")->check(CLI::PositiveNumber);
  return [] {
    namespace fs = std::filesystem;
    const fs::path dir = model.empty() ? default_model_dir() : fs::path(model);
    if (!fs::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "solve: no solver model here (model.json + model.npz); pass --model");
    const SolverModel m = SolverModel::load(dir);
    TakeReadOptions ro;
    ro.min_matched_fraction = min_matched;
    const Take take = read_take(input, m.config(), ro);
    const TakeSolution s = solve_take(m, take, batch);
    const Skeleton sk = solved_skeleton(m, s);
    const Motion motion = solved_motion(sk, s);
    const fs::path bvh = out;
    if (bvh.has_parent_path()) fs::create_directories(bvh.parent_path());
    write_bvh(bvh, sk, motion);
    fs::path data = data_out.empty() ? fs::path(bvh).replace_extension(".json") : fs::path(data_out);
    if (data.extension() == ".npz") {
      write_npz(data, solution_npz(m, take, s));
    } else {
      save_json(data, solution_json(m, take, s));
    }
    std::cout << fmt::format("solved {} ({} frames, {} markers of {} matched, {:.1f} % of samples visible) in "
                             "{:.2f} s ({:.0f} frames/s)\n",
                             input, s.frames, take.labels.matched(), m.num_markers(),
                             100.0 * [&] {
                               std::int64_t n = 0;
                               for (auto v : take.visible) n += v;
                               return take.visible.empty() ? 0.0 : double(n) / double(take.visible.size());
                             }(),
                             s.seconds, s.seconds > 0 ? s.frames / s.seconds : 0.0);
    if (!take.labels.missing.empty())
      std::cout << fmt::format("  missing labels (occluded throughout): {}\n", fmt::join(take.labels.missing, ", "));
    if (!take.labels.extra.empty())
      std::cout << fmt::format("  extra labels (ignored): {}\n", fmt::join(take.labels.extra, ", "));
    if (s.invalid_frames > 0)
      std::cout << fmt::format("  {} frames with no usable marker: kept as the previous valid frame, flagged in "
                               "the data\n", s.invalid_frames);
    const Json metrics = solution_metrics(m, take, s);
    if (!metrics.empty() && metrics["jpe_cm"].is_number())
      std::cout << fmt::format("  against the shard's ground truth: JPE {:.2f} cm, JOE {:.2f} deg\n",
                               metrics["jpe_cm"].get<double>(),
                               metrics["joe_deg"].is_number() ? metrics["joe_deg"].get<double>() : NAN);
    std::cout << fmt::format("  wrote {} and {}\n", bvh.string(), data.string());
    return 0;
  };
}

}  // namespace omc::cli
