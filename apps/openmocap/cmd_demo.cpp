#include "commands.hpp"
namespace omc::cli {
Runner register_demo(CLI::App& app) {
  auto* sub = app.add_subcommand("demo", "Run the main job on built-in defaults");
  (void)sub;
  return [] { return 0; };
}
}  // namespace omc::cli
