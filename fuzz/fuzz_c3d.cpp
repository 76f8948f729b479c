// libFuzzer entry point for the C3D reader: any input must either parse or
// throw omc::Error (anything else, or a crash / sanitizer report, is a bug).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/io/c3d.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    omc::C3dFile f = omc::parse_c3d(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.c3d");
    (void)omc::to_marker_sequence(f);
  } catch (const omc::Error&) {
  }
  return 0;
}
