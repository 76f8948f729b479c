#include "torch_missing.hpp"

#include "openmocap/core/error.hpp"

namespace omc::cli {

Runner torch_missing_runner(const std::string& command, const std::string& module) {
  return [command, module]() -> int {
    throw Error(command + ": this build has no libtorch, so no " + module +
                " module (install libtorch-dev and re-run cmake)");
  };
}

}  // namespace omc::cli
