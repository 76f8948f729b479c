#include "openmocap/io/motion_file.hpp"

#include <algorithm>

#include "openmocap/core/error.hpp"
#include "openmocap/io/asf_amc.hpp"
#include "openmocap/io/bvh.hpp"

namespace omc {
namespace {

std::string lower_ext(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

// The .asf beside `amc` named by the longest prefix of its stem.
std::filesystem::path find_asf(const std::filesystem::path& amc) {
  const std::filesystem::path dir = amc.parent_path();
  const std::string stem = amc.stem().string();
  for (size_t len = stem.size(); len > 0; --len) {
    for (const char* ext : {".asf", ".ASF"}) {
      std::filesystem::path cand = dir / (stem.substr(0, len) + ext);
      std::error_code ec;
      if (std::filesystem::is_regular_file(cand, ec)) return cand;
    }
  }
  throw Error::in_file(amc.string(),
                       "no skeleton found: expected an .asf beside it named by a prefix of '" + stem +
                           "' (e.g. SS.asf for SS_TT.amc)");
}

}  // namespace

MotionFile read_motion(const std::filesystem::path& path) {
  const std::string ext = lower_ext(path);
  if (ext == ".bvh") return read_bvh(path);
  if (ext == ".amc") return read_asf_amc(find_asf(path), path);
  if (ext == ".asf") return read_asf_amc(path, {});
  throw Error::in_file(path.string(), "unknown motion file extension '" + path.extension().string() +
                                          "' (expected .bvh, .amc or .asf)");
}

}  // namespace omc
