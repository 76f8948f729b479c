#pragma once
// Exports of a solved take: BVH (CMU joint names, up axis and units as
// options), glTF 2.0 (joint hierarchy as nodes, one animation), the filled
// C3D (original labels and rate), JSON (solution_json). The glTF optionally
// carries a skinned body mesh (body module: procedural or MakeHuman). See
// docs/FORMATS.md "## Real takes: label maps, exports, QA report".
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/io/bvh.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

struct BodyInstance;

struct BvhExportOptions {
  std::string up = "y";      ///< "y" (BVH/Blender convention) or "z"
  std::string units = "cm";  ///< "cm" (CMU BVH), "m", "mm" or "in"
};
/// The BvhWriteOptions for these options; throws omc::Error for an unknown
/// axis or unit.
BvhWriteOptions bvh_write_options(const BvhExportOptions& options);
/// The BvhReadOptions that read such a file back into metres Z up.
BvhReadOptions bvh_read_options(const BvhExportOptions& options);
void export_bvh(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
                const BvhExportOptions& options = {});

struct GltfExportOptions {
  /// Binary .glb; else .gltf JSON with the buffer embedded as a base64 data URI.
  bool binary = false;
  /// Optional skinned body mesh (nullptr: skeleton and animation only). Its rig
  /// joints are matched by name to the skeleton's joints; see export_gltf.
  std::shared_ptr<const BodyInstance> body;
};
/// glTF 2.0 (Y up, metres, as the spec requires: our Z-up world is rotated by
/// -90 degrees about X): one node per joint (name = joint name, translation =
/// rest offset, children = the hierarchy), a scene whose root is the root
/// joint, and one animation "take" with one sampler and channel for the root
/// translation and one per joint rotation (LINEAR, times = frame / fps).
/// Quaternions keep the sign of the previous frame (no flips in interpolation).
///
/// With options.body: one mesh "body" (POSITION with min/max, NORMAL, JOINTS_0
/// (u8, or u16 above 255 joints), WEIGHTS_0 (the body's top-4 influences,
/// renormalised to sum 1), u32 indices), one skin whose joints are all the
/// skeleton's joint nodes (skin joint j = skeleton joint j, skin.skeleton = the
/// root), and an untransformed node "body" holding mesh and skin (a second
/// scene root). A rig joint is bound to the skeleton joint of the same name; a
/// rig joint the skeleton lacks gives its weight to its nearest ancestor that
/// has one (else the root). inverseBindMatrices: the body's rest rotations are
/// identity (its T-pose), so the bind matrix of skin joint j is the translation
/// to the rest position (Y up) of the rig joint bound to it, and a skeleton
/// joint no rig joint is bound to gets the identity (it carries no weight).
/// The mesh then follows the animation in any glTF viewer: at a frame whose
/// joint world transforms are (R_j, p_j), a vertex goes to
/// sum_j w_j (R_j (v - rest_j) + p_j), the body module's own LBS.
void export_gltf(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
                 const GltfExportOptions& options = {});

/// The filled take as a C3D: observed samples as they came in; samples the
/// solver filled (missing in the input, frame solved) get the solver's
/// markers and residual 0; the rest are missing (residual -1).
///
/// `original` (the input C3D, or nullptr) keeps its labels (the take's own,
/// prefix included), rate, parameters and other points; `first` is the first
/// frame of the take within it (a --first slice: the original is cut to the
/// take's frames). Model markers the take had no label for are not in the
/// original and are not written to it. With an original the positions go back
/// to its frame: p_file = rotation^T p / scale (the inverse of
/// normalise_take_frame; the writer converts metres to its POINT:UNITS).
/// Without an original, a C3D holding the model's K markers in mm, Z up, at
/// the take's rate.
C3dFile filled_c3d(const C3dFile* original, int first, const Take& take, const std::vector<std::string>& take_labels,
                   const std::vector<std::string>& marker_names, const TakeSolution& solution,
                   const Mat3& rotation = Mat3::Identity(), double scale = 1.0);

/// K samples that the solver filled: missing in the input of a solved frame.
std::vector<std::uint8_t> filled_mask(const Take& take, const TakeSolution& solution);

}  // namespace omc
