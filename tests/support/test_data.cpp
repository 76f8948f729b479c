#include "test_data.hpp"

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <vector>

#include <gtest/gtest.h>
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

namespace {

/// The directories temp_dir() made in this process, removed when it exits
/// (a whole suite run left over 100 MB in /tmp before). A process with a
/// failed test keeps them for a look, as does OPENMOCAP_KEEP_TEST_DIRS=1;
/// both say where they are.
class TempDirRegistry {
 public:
  // gtest's UnitTest first, so that it is still there when this is destroyed.
  TempDirRegistry() { (void)::testing::UnitTest::GetInstance(); }
  void add(const std::filesystem::path& dir) {
    std::lock_guard<std::mutex> lock(mutex_);
    dirs_.push_back(dir);
  }
  ~TempDirRegistry() {
    const char* keep_env = std::getenv("OPENMOCAP_KEEP_TEST_DIRS");
    const bool keep = (keep_env && std::string(keep_env) == "1") || ::testing::UnitTest::GetInstance()->Failed();
    for (const auto& dir : dirs_) {
      if (keep) {
        std::fprintf(stderr, "test directory kept: %s\n", dir.c_str());
        continue;
      }
      std::error_code ec;  // never throw from a destructor at exit
      std::filesystem::remove_all(dir, ec);
    }
  }

 private:
  std::mutex mutex_;
  std::vector<std::filesystem::path> dirs_;
};

TempDirRegistry& temp_dirs() {
  static TempDirRegistry registry;
  return registry;
}

}  // namespace

std::filesystem::path temp_dir(const std::string& tag) {
  static std::atomic<int> counter{0};
  auto dir = std::filesystem::temp_directory_path() /
             ("omc_test_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  temp_dirs().add(dir);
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
