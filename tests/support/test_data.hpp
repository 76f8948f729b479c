#pragma once
// Test helpers: where the shared data and the built CLI are.
#include <filesystem>
#include <string>

namespace omc::test {

/// ../shared/data beside the repository, or $OPENMOCAP_DATA when set.
std::filesystem::path data_dir();
/// True when data_dir() exists; tests that need it GTEST_SKIP() otherwise.
bool have_data();
/// data_dir() / relative.
std::filesystem::path data_path(const std::string& relative);
/// The repository root (for assets/).
std::filesystem::path source_dir();
/// The built `openmocap` executable.
std::filesystem::path cli_path();
/// A fresh empty temporary directory, unique per call; removed when the test
/// process exits, unless one of its tests failed or OPENMOCAP_KEEP_TEST_DIRS=1.
std::filesystem::path temp_dir(const std::string& tag);

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};
/// Runs a shell command line and captures its output.
CommandResult run_command(const std::string& command_line);

}  // namespace omc::test

#define OMC_REQUIRE_DATA()                                                   \
  do {                                                                       \
    if (!::omc::test::have_data())                                           \
      GTEST_SKIP() << "shared data not found at " << ::omc::test::data_dir(); \
  } while (0)
