#pragma once
// What the libtorch subcommands (train, eval, compare) do in a build without
// libtorch: they stay registered, so --help lists them, and say why they
// cannot run.
#include <string>

#include "commands.hpp"

namespace omc::cli {

/// A Runner that throws omc::Error("<command>: this build has no libtorch,
/// so no <module> module (install libtorch-dev and re-run cmake)").
Runner torch_missing_runner(const std::string& command, const std::string& module);

}  // namespace omc::cli
