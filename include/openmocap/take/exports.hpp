#pragma once
// Exports of a solved take: BVH (CMU joint names, up axis and units as
// options), glTF 2.0 (joint hierarchy as nodes, one animation), the filled
// C3D (original labels and rate), JSON (solution_json). The glTF optionally
// carries a skinned body mesh (body module: procedural or MakeHuman). See
// docs/FORMATS.md "## Real takes: label maps, exports, QA report".
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

struct BodyInstance;

struct BvhExportOptions {
  std::string up = "y";      ///< "y" (BVH/Blender convention) or "z"
  std::string units = "cm";  ///< "cm" (CMU BVH), "m", "mm", "in" (any unit parse_length_unit knows)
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

/// A body's skin bound onto a skeleton's joints (by name), as the glTF export
/// and the viewer's body mesh use it. A rig joint is bound to the skeleton
/// joint of the same name; a rig joint the skeleton lacks gives its weight to
/// its nearest ancestor that has one (else the root, skeleton joint 0).
struct BodySkinBinding {
  /// Per vertex: up to 4 skeleton joints, weights sorted by decreasing weight,
  /// summing to 1 (influences of rig joints bound to one skeleton joint merged;
  /// unused slots joint 0, weight 0).
  std::vector<std::array<std::uint16_t, 4>> joints;
  std::vector<std::array<float, 4>> weights;
  /// Per skeleton joint: the rig joint whose rest position is its bind
  /// position (skinning x -> R_j (x - rest) + p_j), or -1 when no rig joint is
  /// bound to it (it then carries no weight).
  std::vector<int> rig_of;
};
/// Throws omc::Error (naming `where`) when the body has no mesh or its rig,
/// weights and mesh differ in size.
BodySkinBinding bind_body_to_skeleton(const std::vector<std::string>& joint_names, const BodyInstance& body,
                                      const std::string& where = "body");

/// The optional `mesh` field of the solve JSON and of the viewer page
/// (docs/FORMATS.md "Viewer page"): the body's rest mesh (metres, world Z up,
/// floor z = 0), triangles, and its skin bound onto `joint_names`
/// (bind_body_to_skeleton): base64 little-endian arrays, bind positions as
/// numbers. `kind` names the body ("procedural", "makehuman").
Json body_mesh_json(const BodyInstance& body, const std::vector<std::string>& joint_names, const std::string& kind);

/// The body of a `--mesh` option: nullptr for "none", the procedural body, or
/// MakeHuman from `makehuman_dir` (empty: default_makehuman_dir()); missing
/// MakeHuman assets are one omc::Error naming the folder (`who`: the command).
std::shared_ptr<const BodyInstance> mesh_body(const std::string& kind, const std::filesystem::path& makehuman_dir,
                                              const std::string& who);

/// A decoded `mesh` field.
struct BodyMeshData {
  std::string kind;
  std::vector<std::string> joint_names;
  std::vector<Vec3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::array<std::uint16_t, 4>> joints;
  std::vector<std::array<float, 4>> weights;
  /// Per joint: rest position the joint is bound at; NaN when unbound.
  std::vector<Vec3> bind;
};
/// Decodes and checks a `mesh` field (counts, sizes, indices in range,
/// finite values, weights >= 0 summing to 1 within 1e-3). Throws omc::Error
/// naming `source` and the key (`mesh.<key>`).
BodyMeshData read_body_mesh_json(const Json& mesh, const std::string& source);
/// The skinned vertices of a decoded mesh for one frame's world joint
/// positions and rotations (the page's skinning, in C++: the test reference).
std::vector<Vec3f> skin_body_mesh(const BodyMeshData& mesh, const std::vector<Vec3>& positions,
                                  const std::vector<Quat>& rotations);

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
