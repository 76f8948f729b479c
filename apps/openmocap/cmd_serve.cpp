// PLACEHOLDER: the owner of this command replaces this file.
#include "commands.hpp"
#include "openmocap/core/error.hpp"

namespace omc::cli {

Runner register_serve(CLI::App& app) {
  auto* sub = app.add_subcommand("serve", "(not yet available)");
  sub->group("");
  return [] { throw Error("serve: not implemented yet"); return 1; };
}

}  // namespace omc::cli
