#pragma once
// A skeleton and its animation read from a motion file (BVH, ASF/AMC), in
// the project's conventions: metres, Z-up right-handed world, canonical CMU
// joint names (docs/FORMATS.md "## BVH", "## ASF/AMC").
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/core/types.hpp"
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

struct MotionFile {
  Skeleton skeleton;   ///< canonical joint names, metres, Z up
  Motion motion;       ///< local rotations + root world positions (metres, Z up)
  std::string format;  ///< "bvh", "asf/amc" or "asf" (skeleton only, zero frames)
  /// The file's joint names, one per skeleton joint (same order).
  std::vector<std::string> original_names;
  /// Metres per file length unit that the reader applied (BVH: chosen or
  /// given, see BvhReadOptions::scale; ASF: 0.0254 / ":units length").
  double scale_m_per_unit = 1.0;
  /// How scale_m_per_unit was chosen, for logs ("auto: ... -> cm").
  std::string scale_reason;
  /// True when the file was Y up and has been rotated to Z up.
  bool converted_from_y_up = false;
  /// Leading frames that are not capture data (cgspeed Daz BVH: 1, the
  /// reference frame; otherwise 0). They are kept in `motion`.
  int reference_frames = 0;
  /// Lossless changes the reader made (e.g. a static BVH root folded away).
  std::vector<std::string> notes;
};

/// Reads a motion file, dispatching on the extension (case-insensitive):
///  - `.bvh`: read_bvh() with default options (auto scale, Y up);
///  - `.amc`: the skeleton is the `.asf` beside it whose name is the longest
///    prefix of the AMC's stem (`131_03.amc` -> `131.asf`, `charleston1.amc`
///    -> `charleston.asf`, `zombie.amc` -> `zombie.asf`); 120 fps;
///  - `.asf`: the skeleton with a zero-frame motion.
/// Throws omc::Error for an unknown extension, a missing skeleton or bad input.
MotionFile read_motion(const std::filesystem::path& path);

/// The rotation A from the Y-up file world to the Z-up world: +90 deg about
/// X, p_zup = A p_yup = (x, -z, y); rotations conjugate as A R A^T.
inline Mat3 y_up_to_z_up() {
  Mat3 a;
  a << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return a;
}

}  // namespace omc
