// libFuzzer entry point for the TRC reader: any input must either parse or
// throw omc::Error (anything else, or a crash / sanitizer report, is a bug).
// A take that parses is also written back (TRC, and C3D through
// c3d_with_markers) and re-read, so the writers and the C3D reader's path
// for files we write are exercised too; a written file that does not read
// back is a bug (abort).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "openmocap/core/error.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/c3d_writer.hpp"
#include "openmocap/io/trc.hpp"

namespace {

bool printable(const std::string& s) {
  for (char c : s)
    if (static_cast<unsigned char>(c) < 0x20) return false;
  return s.size() <= 255;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  omc::MarkerSequence m;
  try {
    m = omc::parse_trc(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.trc");
  } catch (const omc::Error&) {
    return 0;
  }
  // TRC: what we read, we can write and read again.
  std::string text;
  try {
    text = omc::format_trc(m);
  } catch (const omc::Error&) {
    return 0;  // e.g. a label the writer refuses
  }
  try {
    const omc::MarkerSequence r = omc::parse_trc(text, "rewritten.trc");
    if (r.frames != m.frames || r.labels != m.labels) std::abort();
  } catch (const omc::Error&) {
    std::abort();
  }
  // C3D: a minimal file from the markers must parse back with the same shape.
  std::string bytes;
  try {
    bytes = omc::format_c3d(omc::c3d_with_markers(nullptr, m, {}));
  } catch (const omc::Error&) {
    return 0;  // limits of the format (65535 points, 255 parameter blocks)
  }
  try {
    const omc::C3dFile c = omc::parse_c3d(bytes, "written.c3d");
    if (c.frames != m.frames || c.point_count != m.marker_count()) std::abort();
    bool labels_ok = true;
    for (const auto& l : m.labels) labels_ok = labels_ok && printable(l);
    if (labels_ok && c.point_labels != m.labels) std::abort();
    (void)omc::to_marker_sequence(c);
  } catch (const omc::Error&) {
    std::abort();
  }
  return 0;
}
