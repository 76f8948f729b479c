#pragma once
// C3D reader (c3d.org "C3D file format user guide"; conventions of BTK and
// ezc3d where the two agree, BTK where they differ — see docs/FORMATS.md).
//
// The reader validates every offset and length against the file size and
// throws omc::Error (with the byte offset) for malformed input. A data
// section shorter than the header claims is not an error: the complete
// frames are read and a line is added to C3dFile::warnings (as ezc3d does).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "openmocap/io/marker_sequence.hpp"

namespace omc {

/// One parameter record of the parameter section.
struct C3dParameter {
  std::string name;
  std::string description;
  int type = 0;            ///< -1 char, 1 byte, 2 int16, 4 float (as stored)
  std::vector<int> dims;   ///< dimensions, first fastest; empty = scalar
  std::vector<std::uint8_t> raw;  ///< values, converted to little-endian Intel layout
  bool locked = false;     ///< negative name length in the file
  std::int64_t offset = 0; ///< byte offset of the record in the file

  /// Number of values (product of dims; 1 for a scalar; for char, characters).
  std::size_t element_count() const;
  /// Numeric values: byte read signed, int16 signed, float as is.
  std::vector<double> as_doubles() const;
  /// Numeric values truncated to int (int16 signed, byte signed).
  std::vector<int> as_ints() const;
  /// Numeric int16 / byte values read as unsigned (POINT:FRAMES, ACTUAL_*_FIELD).
  std::vector<unsigned> as_uints() const;
  /// Char arrays split by the first dimension, each right-trimmed of spaces
  /// and NULs. A 1-D char parameter gives one string; a 0-D gives one string.
  std::vector<std::string> as_strings() const;
};

struct C3dGroup {
  int id = 0;  ///< positive group id (stored negated in the file)
  std::string name;
  std::string description;
  bool locked = false;
  std::vector<C3dParameter> parameters;
  const C3dParameter* find(std::string_view name) const;  ///< case-insensitive
};

enum class C3dProcessor { Intel, DEC, MIPS };

/// BTK's point types: a label listed in POINT:ANGLES, FORCES, MOMENTS,
/// POWERS, SCALARS or REACTIONS has that type, every other point is a marker.
enum class C3dPointType { Marker, Angle, Force, Moment, Power, Scalar, Reaction };

struct C3dEvent {
  std::string label;
  std::string description;
  std::string context;
  double time_s = 0.0;
  bool display = false;
};

/// The 512-byte header block, fields as stored (16-bit words unsigned).
struct C3dHeader {
  int first_block_parameters = 0;   ///< byte 0, 1-based block number
  int key = 0;                      ///< byte 1, 0x50 in conforming files
  int point_count = 0;              ///< word 2
  int analog_values_per_frame = 0;  ///< word 3 (channels * samples per frame)
  int first_frame = 0;              ///< word 4, 1-based
  int last_frame = 0;               ///< word 5, 1-based
  int max_interpolation_gap = 0;    ///< word 6
  float scale = 0.0f;               ///< words 7-8; < 0 means float storage
  int data_start_block = 0;         ///< word 9, 1-based
  int analog_samples_per_frame = 0; ///< word 10
  float frame_rate = 0.0f;          ///< words 11-12
  int label_range_key = 0;          ///< word 148 (12345 when a label/range section exists)
  int label_range_block = 0;        ///< word 149
  int four_char_events_key = 0;     ///< word 150 (12345 when events use 4-char labels)
  int event_count = 0;              ///< word 151
  std::array<float, 18> event_times{};          ///< words 153-188, seconds
  std::array<std::uint8_t, 18> event_display{}; ///< words 189-197, one byte per event
  std::array<std::string, 18> event_labels{};   ///< words 199-234, right-trimmed
};

struct C3dFile {
  std::string name;  ///< the name used in errors and warnings
  C3dHeader header;
  C3dProcessor processor = C3dProcessor::Intel;
  int parameter_blocks = 0;  ///< byte 2 of the parameter section
  std::vector<C3dGroup> groups;

  /// Frames actually read (may be fewer than claimed: see warnings).
  int frames = 0;
  int frames_claimed = 0;
  int first_frame = 1;  ///< 1-based number of the first frame (header or TRIAL:ACTUAL_START_FIELD)
  int last_frame = 0;   ///< first_frame + frames_claimed - 1
  double point_rate = 0.0;   ///< POINT:RATE, else the header frame rate
  double analog_rate = 0.0;  ///< ANALOG:RATE; the point rate when there is no ANALOG:RATE (BTK)
  int point_count = 0;       ///< points per frame (header word 2)
  int analog_channels = 0;   ///< ANALOG:USED (0 when analogs could not be decoded)
  int analog_samples_per_frame = 1;  ///< analog samples per point frame (>= 1)
  bool float_storage = false;        ///< POINT:SCALE < 0
  std::int64_t data_offset = 0;      ///< byte offset of the first frame
  std::vector<std::string> point_labels, point_descriptions;
  std::string point_units;  ///< POINT:UNITS (empty when absent)
  double point_scale = 0.0; ///< POINT:SCALE, else the header scale
  std::vector<std::string> analog_labels, analog_descriptions, analog_units;
  std::vector<double> analog_scale, analog_offset;  ///< per channel
  double analog_gen_scale = 1.0;
  bool analog_unsigned = false;     ///< ANALOG:FORMAT == "UNSIGNED" (integer files)
  std::vector<int> analog_gains;    ///< ANALOG:GAIN per channel (empty when absent): 1 +-10V, 2 +-5V, 3 +-2.5V, 4 +-1.25V, 5 +-1V
  std::vector<C3dPointType> point_types;  ///< per point
  std::vector<C3dEvent> events;
  std::vector<std::string> warnings;

  /// frames*point_count, frame-major, file units (no unit conversion).
  /// Invalid samples: xyz (0,0,0), residual -1, camera mask 0.
  std::vector<Eigen::Vector3f> points;
  std::vector<float> residuals;
  std::vector<std::uint8_t> camera_masks;  ///< 7 bits, bit i = camera i+1
  /// (frames*analog_samples_per_frame) x analog_channels, row-major:
  /// analogs[s * channels + c], scaled as BTK: (raw - OFFSET) * GEN_SCALE * SCALE.
  std::vector<float> analogs;

  const C3dGroup* group(std::string_view name) const;  ///< case-insensitive
  const C3dParameter* parameter(std::string_view group, std::string_view name) const;
  const Eigen::Vector3f& point(int frame, int index) const {
    return points[static_cast<std::size_t>(frame) * point_count + index];
  }
  float residual(int frame, int index) const {
    return residuals[static_cast<std::size_t>(frame) * point_count + index];
  }
  float analog(int sample, int channel) const {
    return analogs[static_cast<std::size_t>(sample) * analog_channels + channel];
  }
  int analog_sample_count() const { return frames * analog_samples_per_frame; }
};

/// Metres per POINT unit (POINT:UNITS; empty = mm). Throws omc::Error naming
/// the file for a unit it does not know.
double c3d_metres_per_unit(const C3dFile& file);

/// Reads a C3D file; throws omc::Error naming the file and byte offset.
C3dFile read_c3d(const std::filesystem::path& path);
/// Parses C3D bytes; `name` is used in errors. Throws omc::Error only.
C3dFile parse_c3d(std::string_view bytes, const std::string& name);
/// Metres (POINT:UNITS mm/cm/dm/m/in; absent -> mm), missing -> visible 0 and
/// (0,0,0); residual in metres (-1 for missing samples).
MarkerSequence to_marker_sequence(const C3dFile& file);
/// read_c3d + to_marker_sequence.
MarkerSequence read_c3d_markers(const std::filesystem::path& path);

}  // namespace omc
