#pragma once
// Units and axes of a real take: the readers convert the file's stated units
// (C3D POINT:UNITS, TRC Units, SFU mm) to metres, but files lie (a C3D that
// says "m" holding millimetres) and capture systems disagree on the up axis.
// normalise_take_frame checks the data (body extent, head above feet) and
// converts the take to our frame, metres Z up, before solving; --units and
// --up override. See docs/FORMATS.md "## Real takes: label maps, exports,
// QA report".
#include <string>
#include <vector>

#include "openmocap/core/types.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

struct TakeFrameOptions {
  /// What the file's numbers are in: "auto" (the file's own units, corrected
  /// when the body extent is implausible), or "m", "dm", "cm", "mm", "in".
  std::string units = "auto";
  /// The data's up axis: "auto" (head markers above foot markers, else the
  /// dominant vertical spread), or "x", "y", "z", "-x", "-y", "-z".
  std::string up = "auto";
  /// Plausible median body extent (largest distance between two visible
  /// markers of a frame) of a person, metres: outside it "auto" rescales.
  double min_extent_m = 0.5, max_extent_m = 3.0;
};

struct TakeFrameReport {
  std::string file_units;   ///< what the reader assumed (take.units)
  std::string units;        ///< what the numbers were taken to be in
  double scale = 1.0;       ///< applied on top of the reader's conversion
  std::string units_reason;
  double extent_m = 0.0;    ///< median body extent after conversion
  std::string up;           ///< the data's up axis as read ("z", "-y", ...)
  std::string up_reason;
  Mat3 rotation = Mat3::Identity();  ///< applied: data -> Z up
  std::vector<std::string> warnings;
};

/// Metres per unit of "m", "dm", "cm", "mm", "in" (case-insensitive);
/// throws omc::Error for anything else.
double metres_per_unit(const std::string& unit);
/// The proper rotation taking `up` ("x", "-y", ...) onto +Z (Y up -> (x, -z, y)).
Mat3 rotation_to_z_up(const std::string& up);

/// Detects (or applies the overrides for) units and up axis and converts
/// take.positions to metres Z up in place. `marker_names` are the take's
/// markers (the model's layout order); `layout` the layout name, used to
/// find head and foot markers (cmu41, sfu53; other layouts fall back to
/// the names). Ground truth of a converted take is dropped (a warning says
/// so). Throws omc::Error for an unknown unit or axis.
TakeFrameReport normalise_take_frame(Take& take, const std::vector<std::string>& marker_names,
                                     const std::string& layout, const TakeFrameOptions& options = {});

/// Keeps frames [first, first + count) (count < 0: to the end). Throws
/// omc::Error when first is past the take.
void slice_take(Take& take, int first, int count);

}  // namespace omc
