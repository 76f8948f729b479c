#pragma once
// Each subcommand lives in its own cmd_<name>.cpp and registers itself here.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace omc::cli {

/// Registers a subcommand on `app`. The returned callback runs it and gives
/// the exit code; main() calls only the one the user chose.
using Runner = std::function<int()>;
Runner register_info(CLI::App& app);
Runner register_demo(CLI::App& app);
Runner register_convert(CLI::App& app);
Runner register_stats(CLI::App& app);
Runner register_synth(CLI::App& app);
Runner register_remask(CLI::App& app);       // cmd_remask.cpp (derived occlusion: random-only, real gaps)
Runner register_layouts(CLI::App& app);
Runner register_train(CLI::App& app);
Runner register_eval(CLI::App& app);
Runner register_refine_calibrate(CLI::App& app);  // cmd_refine_calibrate.cpp (segment refinement)
Runner register_solve(CLI::App& app);
Runner register_view(CLI::App& app);         // cmd_view.cpp (viewer page)
Runner register_serve(CLI::App& app);        // cmd_serve.cpp (live UDP solving)
Runner register_stream_client(CLI::App& app);  // cmd_stream_client.cpp (client / load generator)
Runner register_ik(CLI::App& app);           // cmd_ik.cpp (Ceres IK baseline)
Runner register_compare(CLI::App& app);      // cmd_compare.cpp (tables of every method)

/// `--mirror-rotation card|on|off` (SolveOptions::mirror_rotation) into
/// `value`, which the runner turns into the option with
/// parse_mirror_rotation; `more` ends the help text.
inline CLI::Option* add_mirror_rotation_option(CLI::App* sub, std::string& value, const std::string& more = "") {
  return sub
      ->add_option("--mirror-rotation", value,
                   "Rotation net also on the mirror image of each solved frame, rotations averaged (about 1.2x the "
                   "time): card (as the model card says), on or off" + more)
      ->check(CLI::IsMember({"card", "on", "off"}));
}

}  // namespace omc::cli
