// libFuzzer target: the input is an ASF and an AMC separated by the first
// "\n%%\n" (no separator: ASF only, then the built-in two-bone skeleton
// reads the whole input as AMC). Only omc::Error may escape the parsers.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/io/asf_amc.hpp"

namespace {
const char* kAsf =
    ":units\n length 0.45\n angle deg\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n position 0 0 0\n"
    " orientation 0 0 0\n:bonedata\n begin\n id 1\n name a\n direction 1 0 0\n length 2\n axis 0 0 90 XYZ\n"
    " dof rx ry rz\n end\n begin\n id 2\n name b\n direction 0 1 0\n length 1\n axis 0 0 0 XYZ\n dof rz\n"
    " end\n:hierarchy\n begin\n root a\n a b\n end\n";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const size_t sep = text.find("\n%%\n");
  try {
    if (sep == std::string_view::npos) {
      try {
        (void)omc::parse_asf(text, "fuzz.asf");
      } catch (const omc::Error&) {
      }
      static const omc::AsfSkeleton fixed = omc::parse_asf(kAsf, "fixed.asf");
      (void)omc::parse_amc(text, "fuzz.amc", fixed);
    } else {
      const omc::AsfSkeleton asf = omc::parse_asf(text.substr(0, sep), "fuzz.asf");
      (void)omc::parse_amc(text.substr(sep + 4), "fuzz.amc", asf);
    }
  } catch (const omc::Error&) {
  }
  return 0;
}
