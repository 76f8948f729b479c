#pragma once
// SFU motion-capture text exports (Vicon "Frames, X Y Z per marker" tab
// tables, e.g. markers/real/sfu/*.txt). See docs/FORMATS.md ("## SFU text").
#include <filesystem>
#include <string>
#include <string_view>

#include "openmocap/io/marker_sequence.hpp"

namespace omc {

/// The SFU capture rate; the export does not state it.
inline constexpr double kSfuDefaultFps = 120.0;

/// Reads an SFU text export. Positions in metres (the file is in mm), rotated
/// from the file's Y-up frame to Z-up ((x, y, z) -> (x, -z, y)); a sample is
/// missing when any of its fields is blank or all three are exactly 0.
/// Labels are the file's ("Subject0005:ARIEL"). Throws omc::Error naming the
/// file and 1-based line for a malformed line.
MarkerSequence read_sfu_text(const std::filesystem::path& path, double fps = kSfuDefaultFps);

/// The same from text in memory; `name` is used in errors.
MarkerSequence parse_sfu_text(std::string_view text, const std::string& name, double fps = kSfuDefaultFps);

}  // namespace omc
