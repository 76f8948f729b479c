// C3D writer. See include/openmocap/io/c3d_writer.hpp and docs/FORMATS.md ("## C3D writer").
#include "openmocap/io/c3d_writer.hpp"

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"

namespace omc {

std::string format_c3d(const C3dFile& file, const C3dWriteOptions&) {
  throw Error::in_file(file.name, "C3D writing is not implemented yet");
}
void write_c3d(const std::filesystem::path& path, const C3dFile& file, const C3dWriteOptions& options) {
  write_file_atomic(path, format_c3d(file, options));
}
C3dFile c3d_with_markers(const C3dFile*, const MarkerSequence&, const std::vector<std::uint8_t>&,
                         const C3dFromMarkersOptions&) {
  throw Error("c3d_with_markers is not implemented yet");
}

}  // namespace omc
