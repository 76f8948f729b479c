// PLACEHOLDER: the owner of this command replaces this file.
#include "commands.hpp"
#include "openmocap/core/error.hpp"

namespace omc::cli {

Runner register_stream_client(CLI::App& app) {
  auto* sub = app.add_subcommand("stream-client", "(not yet available)");
  sub->group("");
  return [] { throw Error("stream-client: not implemented yet"); return 1; };
}

}  // namespace omc::cli
