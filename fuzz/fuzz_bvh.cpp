// libFuzzer target: BVH text -> parse_bvh (and the writer on success). Any
// exception other than omc::Error, a crash or a sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/io/bvh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    omc::BvhReadOptions options;
    options.y_up = size % 2 == 0;
    const omc::MotionFile mf = omc::parse_bvh(text, "fuzz.bvh", options);
    if (mf.motion.frames < 64) (void)omc::format_bvh(mf.skeleton, mf.motion);
  } catch (const omc::Error&) {
  }
  return 0;
}
