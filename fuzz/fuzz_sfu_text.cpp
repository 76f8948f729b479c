// libFuzzer entry point for the SFU text reader: parse or omc::Error only.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/io/sfu_text.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    (void)omc::parse_sfu_text(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.txt", 120.0);
  } catch (const omc::Error&) {
  }
  return 0;
}
