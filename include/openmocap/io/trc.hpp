#pragma once
// TRC marker files in the OpenSim layout (tab separated):
//   PathFileType  4  (X/Y/Z)  <name>
//   DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
//   <their values>
//   Frame#  Time  <label>  ""  ""  <label> ...
//   ""  ""  X1  Y1  Z1  X2 ...
//   (optional blank line)
//   <frame> <time> <x> <y> <z> ...
// Gaps are empty fields. See docs/FORMATS.md ("## TRC") for what is accepted.
#include <filesystem>
#include <string>
#include <string_view>

#include "openmocap/io/marker_sequence.hpp"

namespace omc {

/// Reads a TRC file: positions in metres (Units mm, cm, dm, m or in),
/// source_format "trc", up_axis "unknown" (the take module detects axes).
/// Throws omc::Error naming the file and the 1-based line.
MarkerSequence read_trc(const std::filesystem::path& path);
/// Parses TRC text; `name` is used in errors.
MarkerSequence parse_trc(std::string_view text, const std::string& name);

struct TrcWriteOptions {
  /// Units written ("mm", "cm", "dm", "m" or "in"): the Units header field.
  std::string units = "mm";
  /// Decimals after the point.
  int precision = 5;
  /// Our world is right-handed Z up; OpenSim is Y up. When true, a point
  /// (x, y, z) is written as (x, z, -y): the inverse of the rotation the Y-up
  /// readers apply (docs/CONVENTIONS.md, +90 degrees about X).
  bool y_up = false;
  /// Name written on the PathFileType line (default: the file name).
  std::string file_name;
};

/// TRC text for `markers` (missing samples as empty fields).
std::string format_trc(const MarkerSequence& markers, const TrcWriteOptions& options = {});
/// format_trc written atomically to `path`.
void write_trc(const std::filesystem::path& path, const MarkerSequence& markers, const TrcWriteOptions& options = {});

}  // namespace omc
