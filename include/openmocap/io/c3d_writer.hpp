#pragma once
// C3D writer (c3d.org "C3D file format user guide", as ezc3d and BTK write
// it): Intel little-endian, float storage by default, the header block with
// its events, every group and parameter of the C3dFile (the few that
// describe the data layout are rewritten to match what is written), the 3D
// point data and the analog data. See docs/FORMATS.md ("## C3D writer").
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/io/c3d.hpp"
#include "openmocap/io/marker_sequence.hpp"

namespace omc {

struct C3dWriteOptions {
  /// Float storage (POINT:SCALE < 0) keeps every coordinate the reader gave
  /// exactly; integer storage (int16 * |POINT:SCALE|) is smaller but lossy
  /// and fails with omc::Error when a value does not fit in an int16.
  bool float_storage = true;
};

/// The bytes of a C3D file for `file`. Uses file.points / residuals /
/// camera_masks / analogs with file.frames, point_count, analog_channels,
/// analog_samples_per_frame, first_frame, point_rate, analog_rate,
/// point_scale and events; every group and parameter of file.groups is kept
/// (POINT:USED, FRAMES, SCALE, DATA_START, RATE, ANALOG:USED, RATE and
/// TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD are updated to the data).
/// Throws omc::Error (naming file.name) when the arrays do not match the
/// counts or a value cannot be stored.
std::string format_c3d(const C3dFile& file, const C3dWriteOptions& options = {});

/// format_c3d written atomically to `path`.
void write_c3d(const std::filesystem::path& path, const C3dFile& file, const C3dWriteOptions& options = {});

struct C3dFromMarkersOptions {
  /// POINT:UNITS of a C3D built without an original ("mm", "cm", "m", ...).
  std::string units = "mm";
  /// POINT:SCALE of a C3D built without an original; |scale| (in `units`) is
  /// the residual resolution, so -0.1 mm stores residuals to 0.1 mm up to
  /// 25.5 mm.
  double scale = -0.1;
};

/// The C3D to write for a solved or gap-filled take.
///
/// `filled` is empty (nothing filled) or has one flag per sample of
/// `markers` (frame-major, like markers.visible). A sample is written when it
/// is visible or filled; a filled sample gets residual 0 and camera mask 0
/// (C3D's "interpolated" convention), an observed one keeps its original
/// residual and camera mask (or, without one, markers.residual, else the
/// smallest positive residual |POINT:SCALE| so it does not read back as
/// filled); any other sample is missing (xyz 0, residual -1).
///
/// With `original`: its parameters, analogs, events, rate, POINT:UNITS and
/// point order are kept; the points whose label is in `markers` get the
/// markers' samples (metres converted to the original units; the j-th point
/// with a label takes the j-th marker with it), the others keep their own.
/// markers.frames must equal original->frames.
///
/// Without: a minimal valid C3D (POINT, ANALOG and TRIAL groups) holding
/// `markers` in options.units at markers.fps.
///
/// Throws omc::Error on mismatched sizes, unknown units or a non-positive rate.
C3dFile c3d_with_markers(const C3dFile* original, const MarkerSequence& markers,
                         const std::vector<std::uint8_t>& filled, const C3dFromMarkersOptions& options = {});

}  // namespace omc
