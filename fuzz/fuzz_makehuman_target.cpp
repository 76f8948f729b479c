// libFuzzer target: the MakeHuman morph-target parser must either return
// offsets for valid vertex indices or throw omc::Error.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/body/makehuman.hpp"
#include "openmocap/core/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    omc::parse_target(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.target", 19158);
  } catch (const omc::Error&) {
  }
  return 0;
}
