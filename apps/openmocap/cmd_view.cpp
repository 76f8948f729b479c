// PLACEHOLDER: the owner of this command replaces this file.
#include "commands.hpp"
#include "openmocap/core/error.hpp"

namespace omc::cli {

Runner register_view(CLI::App& app) {
  auto* sub = app.add_subcommand("view", "(not yet available)");
  sub->group("");
  return [] { throw Error("view: not implemented yet"); return 1; };
}

}  // namespace omc::cli
