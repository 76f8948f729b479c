// libFuzzer target: the OBJ parser must either return a mesh or throw omc::Error.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/io/obj.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    auto mesh = omc::parse_obj(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.obj");
    for (const auto& t : mesh.triangles)
      for (int k = 0; k < 3; ++k)
        if (t.v[k] < 0 || t.v[k] >= static_cast<int>(mesh.positions.size())) __builtin_trap();
  } catch (const omc::Error&) {
  }
  return 0;
}
