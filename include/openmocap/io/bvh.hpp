#pragma once
// BVH (Biovision hierarchy) reader and writer. See docs/FORMATS.md "## BVH".
//
// Reading: any channel order and any subset of the six channels per joint;
// rotation channels compose left to right (R = R_c0 R_c1 R_c2); position
// channels replace the joint's OFFSET components. Position channels of a
// non-root joint must be constant over the take (they become its offset),
// except for the only child of the root (Bandai files: `joint_Root` is a
// ground reference and `Hips` carries the translation): then the root is
// dropped and that child becomes the root, every other joint's world motion
// kept exactly (a line in MotionFile::notes says so). Anything else throws
// omc::Error naming the joint.
#include <filesystem>
#include <string>
#include <string_view>

#include "openmocap/core/rotation.hpp"
#include "openmocap/io/motion_file.hpp"

namespace omc {

struct BvhReadOptions {
  /// Metres per file unit; 0 = auto (bvh_auto_scale(), the chosen value and
  /// the reason are reported in MotionFile::scale_m_per_unit/scale_reason).
  double scale = 0;
  /// The file is Y up (BVH convention): rotate to Z up on load.
  bool y_up = true;
};

/// Reads a BVH file. Throws omc::Error (file, 1-based line, what was
/// expected) for malformed input.
MotionFile read_bvh(const std::filesystem::path& path, const BvhReadOptions& options = {});
/// Parses BVH text; `name` is the file name used in errors.
MotionFile parse_bvh(std::string_view text, const std::string& name, const BvhReadOptions& options = {});

/// The auto-scale rule. `span` is the skeleton's span in file units: the
/// longest path between two leaves of the rest skeleton (End Sites
/// included), summing bone lengths (so it does not depend on the rest pose).
/// For an adult human it is about 2.0 m (fingertip to toe tip). The rule
/// picks, among m (1), ASF units (0.0254/0.45), inches (0.0254), cm (0.01)
/// and mm (0.001), the unit whose span is closest to 2.0 m on a log scale.
/// Returns the scale and writes a one-line reason.
double bvh_auto_scale(double span, std::string* reason = nullptr);
/// The span used by bvh_auto_scale() (in the skeleton's own units).
double skeleton_span(const Skeleton& skeleton);

struct BvhWriteOptions {
  double units_per_metre = 100;  ///< file units per metre (100: centimetres)
  bool y_up = true;              ///< write a Y-up file (rotate Z up -> Y up)
  EulerOrder order = EulerOrder::parse("ZXY");  ///< rotation channel order of every joint
  int precision = 9;             ///< decimals of every number (9: round trip << 1e-6 m)
};

/// Writes a BVH file atomically: ROOT with 6 channels (Xposition Yposition
/// Zposition, then the rotations in `order`), JOINTs with 3 rotation
/// channels, an End Site under every leaf (offset 0 where the skeleton has
/// none), "Frame Time" = 1 / fps. Names are written as in the skeleton.
void write_bvh(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
               const BvhWriteOptions& options = {});
/// The text write_bvh() writes.
std::string format_bvh(const Skeleton& skeleton, const Motion& motion, const BvhWriteOptions& options = {});

}  // namespace omc
