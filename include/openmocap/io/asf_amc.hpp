#pragma once
// Acclaim ASF (skeleton) / AMC (motion) reader, as used by the CMU database.
// See docs/FORMATS.md "## ASF/AMC".
//
// The ASF skeleton is converted to the project's Skeleton (BVH model,
// identity rest orientation): joint = the start of an ASF bone; a joint's
// offset = its parent bone's direction * length (children of the root:
// offset 0); the local rotation of bone b is L_b = C_b M_b C_b^-1 (C_b from
// `axis`, M_b from the AMC values, both fixed-axis in their listed order),
// so world_b = world_parent * L_b (the CMU amc_parser formula). Lengths in
// metres (1 ASF unit = 0.0254 / `:units length` m), Y up rotated to Z up.
// AMC values are never clamped to the ASF `limits`.
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "openmocap/core/rotation.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

/// Degrees of freedom of ASF/AMC: translations, rotations, bone length.
enum class AsfDof { TX, TY, TZ, RX, RY, RZ, L };

struct AsfBone {
  int id = 0;
  std::string name;
  int parent = -1;                ///< bone index; -1 for the root
  Vec3 direction = Vec3::Zero();  ///< unit vector in the ASF world at rest
  double length = 0;              ///< ASF length units
  Vec3 axis_angles = Vec3::Zero();  ///< `axis` ax ay az (radians), per X, Y, Z
  std::string axis_order = "XYZ";   ///< `axis` order letters (fixed-axis)
  Mat3 C = Mat3::Identity();        ///< axis matrix in the ASF world
  std::vector<AsfDof> dofs;         ///< `dof`, in file order (AMC value order)
  std::vector<std::pair<double, double>> limits;  ///< as given; never applied
  std::int64_t line = 0;            ///< line of its `begin` (root: `:root`)
};

struct AsfReadOptions {
  bool y_up = true;  ///< the ASF world is Y up (CMU): rotate to Z up
};

/// An ASF file, parsed, with its conversion to a Skeleton.
struct AsfSkeleton {
  std::string file;
  std::string name;           ///< `:name`
  double mass_unit = 1.0;     ///< `:units mass`
  double length_unit = 1.0;   ///< `:units length` (1 unit = 1/length inch)
  bool degrees = true;        ///< `:units angle deg` (else rad)
  /// bones[0] is the root (its dofs: `:root order`; C: `:root axis` with
  /// `orientation`); the others in :bonedata order.
  std::vector<AsfBone> bones;
  Vec3 root_position = Vec3::Zero();  ///< `:root position` (ASF units)
  bool y_up = true;                   ///< converted from Y up
  double scale_m_per_unit = 0.0254;   ///< 0.0254 / length_unit

  /// The converted skeleton: one joint per bone (depth-first from the
  /// root), canonical names, metres, Z up.
  Skeleton skeleton;
  std::vector<std::string> original_names;  ///< ASF bone name per joint
  std::vector<int> joint_bone;              ///< joint -> bone index
  std::vector<int> bone_joint;              ///< bone index -> joint

  /// Bone index by ASF name (exact), or -1.
  int find_bone(std::string_view name) const;
};

/// Parses ASF text; throws omc::Error (file, 1-based line, what was
/// expected) for malformed input (missing :bonedata / :hierarchy, unknown
/// bone in the hierarchy, cycles, bad numbers, translation or length dofs on
/// a non-root bone, which this model cannot represent).
AsfSkeleton parse_asf(std::string_view text, const std::string& name, const AsfReadOptions& options = {});
AsfSkeleton read_asf(const std::filesystem::path& path, const AsfReadOptions& options = {});

struct AmcReadOptions {
  double fps = 120;  ///< AMC has no frame time; CMU captured at 120 fps
  /// A last frame that lacks bone lines (a file cut short, as the shared
  /// golf_01.amc is) is dropped with a note instead of being an error. A
  /// bone missing from any other frame is always an error.
  bool drop_incomplete_last_frame = true;
};

/// Parses AMC text against its skeleton: every frame number must follow the
/// previous one, every bone with dofs must appear once per frame with
/// exactly its dof count of values; an unknown bone, a missing value, a
/// non-number or a non-finite value throws omc::Error with the line.
/// `notes`, when given, receives a line for every lenient step taken.
Motion parse_amc(std::string_view text, const std::string& name, const AsfSkeleton& skeleton,
                 const AmcReadOptions& options = {}, std::vector<std::string>* notes = nullptr);
Motion read_amc(const std::filesystem::path& path, const AsfSkeleton& skeleton, const AmcReadOptions& options = {},
                std::vector<std::string>* notes = nullptr);

/// The rest pose (every AMC value zero) as a one-frame motion: identity
/// local rotations (L_b = C_b C_b^-1), the root at `:root position`.
Motion asf_rest_motion(const AsfSkeleton& skeleton, double fps = 120);

/// ASF + AMC as a MotionFile (format "asf/amc"); an empty `amc` path gives
/// the skeleton alone with a zero-frame motion (format "asf").
MotionFile read_asf_amc(const std::filesystem::path& asf, const std::filesystem::path& amc,
                        const AmcReadOptions& options = {});

}  // namespace omc
