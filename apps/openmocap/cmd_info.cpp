#include "commands.hpp"
namespace omc::cli {
Runner register_info(CLI::App& app) {
  auto* sub = app.add_subcommand("info", "Describe a motion, marker or body file");
  (void)sub;
  return [] { return 0; };
}
}  // namespace omc::cli
