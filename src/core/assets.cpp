#include "openmocap/core/assets.hpp"

#include <cstdlib>

namespace omc {

std::filesystem::path assets_dir() {
  if (const char* env = std::getenv("OPENMOCAP_ASSETS"); env && *env) return env;
  return std::filesystem::path(OPENMOCAP_SOURCE_DIR) / "assets";
}

std::filesystem::path shared_data_dir() {
  if (const char* env = std::getenv("OPENMOCAP_DATA"); env && *env) return env;
  return (std::filesystem::path(OPENMOCAP_SOURCE_DIR) / ".." / "shared" / "data").lexically_normal();
}

}  // namespace omc
