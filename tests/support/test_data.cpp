#include "test_data.hpp"

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <sys/wait.h>
#include <unistd.h>

namespace omc::test {

std::filesystem::path data_dir() {
  if (const char* env = std::getenv("OPENMOCAP_DATA"); env && *env) return env;
  return std::filesystem::path(OPENMOCAP_DEFAULT_DATA_DIR).lexically_normal();
}

bool have_data() { return std::filesystem::is_directory(data_dir()); }

std::filesystem::path data_path(const std::string& relative) { return data_dir() / relative; }

std::filesystem::path source_dir() { return OPENMOCAP_SOURCE_DIR; }

std::filesystem::path cli_path() { return OPENMOCAP_CLI_PATH; }

std::filesystem::path temp_dir(const std::string& tag) {
  static std::atomic<int> counter{0};
  auto dir = std::filesystem::temp_directory_path() /
             ("omc_test_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

CommandResult run_command(const std::string& command_line) {
  CommandResult result;
  std::string cmd = command_line + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) result.output.append(buf.data(), n);
  int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

}  // namespace omc::test
