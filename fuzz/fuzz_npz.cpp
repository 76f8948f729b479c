// libFuzzer target: the npz/npy parser must either return arrays whose data
// matches their shape, or throw omc::Error.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/core/npz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    for (const auto& [key, a] : omc::parse_npz(bytes, "fuzz.npz"))
      if (a.data.size() != a.size() * a.item_size()) __builtin_trap();
  } catch (const omc::Error&) {
  }
  try {
    auto a = omc::decode_npy(bytes, "fuzz.npy");
    if (a.data.size() != a.size() * a.item_size()) __builtin_trap();
  } catch (const omc::Error&) {
  }
  return 0;
}
