// openmocap: one command-line tool for every job (ARCHITECTURE.md).
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <map>

#include "commands.hpp"
#include "openmocap/core/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"OpenMoCap-cpp: labelled optical markers to clean skeletal animation"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("openmocap ") + OPENMOCAP_VERSION);

  std::map<CLI::App*, omc::cli::Runner> runners;
  auto add = [&](omc::cli::Runner (*reg)(CLI::App&)) {
    auto before = app.get_subcommands({});
    auto runner = reg(app);
    auto after = app.get_subcommands({});
    runners[after.back()] = std::move(runner);
    (void)before;
  };
  add(&omc::cli::register_info);
  add(&omc::cli::register_demo);
  add(&omc::cli::register_convert);
  add(&omc::cli::register_stats);
  add(&omc::cli::register_synth);
  add(&omc::cli::register_remask);
  add(&omc::cli::register_layouts);
  add(&omc::cli::register_train);
  add(&omc::cli::register_eval);
  add(&omc::cli::register_refine_calibrate);
  add(&omc::cli::register_solve);
  add(&omc::cli::register_view);
  add(&omc::cli::register_serve);
  add(&omc::cli::register_stream_client);
  add(&omc::cli::register_ik);
  add(&omc::cli::register_compare);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (auto* sub : app.get_subcommands()) return runners.at(sub)();
  } catch (const omc::Error& e) {
    std::fprintf(stderr, "openmocap: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "openmocap: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
