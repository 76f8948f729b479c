// TRC reader and writer. See include/openmocap/io/trc.hpp and docs/FORMATS.md ("## TRC").
#include "openmocap/io/trc.hpp"

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"

namespace omc {

MarkerSequence parse_trc(std::string_view, const std::string& name) {
  throw Error::in_file(name, "TRC reading is not implemented yet");
}
MarkerSequence read_trc(const std::filesystem::path& path) { return parse_trc(read_file(path), path.string()); }
std::string format_trc(const MarkerSequence&, const TrcWriteOptions&) { throw Error("TRC writing is not implemented yet"); }
void write_trc(const std::filesystem::path& path, const MarkerSequence& m, const TrcWriteOptions& o) {
  write_file_atomic(path, format_trc(m, o));
}

}  // namespace omc
