// PLACEHOLDER: the owner of this command replaces this file.
#include "commands.hpp"
#include "openmocap/core/error.hpp"

namespace omc::cli {

Runner register_ik(CLI::App& app) {
  auto* sub = app.add_subcommand("ik", "(not yet available)");
  sub->group("");
  return [] { throw Error("ik: not implemented yet"); return 1; };
}

}  // namespace omc::cli
