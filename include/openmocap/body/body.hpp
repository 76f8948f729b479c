#pragma once
// Human bodies for the simulator: an immutable BodyModel (assets loaded once)
// builds immutable BodyInstance objects (one per shape): rest mesh, skeleton
// with the 31 canonical CMU joint names, sparse skinning weights. Per-frame
// state lives in a SkinWorkspace (skinning.hpp), never in the instance.
//
// Frame of every instance: metres, Z up, right-handed, the body faces -Y with
// its left at +X, rest pose = the CMU T-pose (all AMC angles zero: arms along
// +-X, femur and tibia 20 degrees out from vertical as in the CMU ASF, spine
// vertical), identity rest rotations, and the floor at z = 0 (the lowest rest
// vertex has z = 0).
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/core/types.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

enum class BodyKind { MakeHuman, Procedural };
const char* to_string(BodyKind kind);

/// Shape parameters, all in [0, 1]. Defaults are MakeHuman's defaults (the
/// "default human", 1.66 m). MakeHuman uses all of them with MakeHuman's
/// blending (README of the assets). The procedural body uses height
/// (1.50 m at 0 ... 1.70 m at 0.5 ... 1.90 m at 1), weight and muscle (girth),
/// gender (shoulder vs hip width, chest) and proportions (leg length).
struct BodyShape {
  double gender = 0.5;       ///< 0 female, 1 male
  double age = 0.5;          ///< 0.1875 = 10 y, 0.5 = 25 y, 1 = 90 y (MakeHuman: >= 0.1875 only, no baby targets)
  double muscle = 0.5;
  double weight = 0.5;
  double height = 0.5;
  double proportions = 0.5;  ///< 1 = ideal, 0 = uncommon
  double cupsize = 0.5;      ///< female breast targets (MakeHuman only)
  double firmness = 0.5;
  double african = 1.0 / 3, asian = 1.0 / 3, caucasian = 1.0 / 3;  ///< normalised to sum 1

  /// The 8 macro values (gender, age, muscle, weight, height, proportions,
  /// cupsize, firmness), e.g. for the dataset's body_shape array.
  std::vector<float> vector() const;
  /// Throws omc::Error when a value is outside [0, 1] or the races sum to 0.
  void validate() const;
};

/// Sparse skinning weights: up to kMaxInfluences per vertex, sorted by
/// decreasing weight, summing to 1; unused slots have weight 0 and joint 0.
struct SkinWeights {
  static constexpr int kMaxInfluences = 4;
  std::vector<std::array<std::uint16_t, kMaxInfluences>> joints;
  std::vector<std::array<float, kMaxInfluences>> weights;
  size_t size() const { return joints.size(); }
};

/// One body of one shape, immutable, shared between threads.
struct BodyInstance {
  BodyKind kind = BodyKind::Procedural;
  BodyShape shape;
  Skeleton skeleton;                         ///< canonical CMU names, offsets = head(child) - head(parent)
  std::vector<Vec3> rest_joints;             ///< world rest positions (root included), floor z = 0
  std::vector<Vec3> rest_tails;              ///< world rest bone tails (head -> tail = bone direction)
  std::vector<Vec3f> rest_vertices;          ///< render mesh, world rest
  std::vector<Vec3f> rest_normals;           ///< unit, area-weighted
  std::vector<std::array<int, 3>> triangles; ///< counter-clockwise seen from outside
  SkinWeights weights;
  std::vector<int> vertex_dominant_joint;    ///< joint with the largest weight
  std::vector<int> triangle_dominant_joint;  ///< joint with the largest summed weight over its corners
  /// The joint a triangle moves with rigidly (every corner skinned to it
  /// with weight 1), or -1 when it deforms: the rigid parts a ray caster may
  /// move as a whole (Raycaster::set_rigid_parts). Empty: not computed.
  std::vector<int> triangle_rigid_joint;
  /// Triangle area by joint lookup etc. are left to callers.

  int vertex_count() const { return static_cast<int>(rest_vertices.size()); }
  int triangle_count() const { return static_cast<int>(triangles.size()); }
  int joint_count() const { return skeleton.size(); }
  /// Highest rest vertex z (the standing height, metres).
  double height() const;
  /// FK rest pose (identity rotations, root at rest_joints[0]).
  Pose rest_pose() const;
};

struct BodyOptions {
  /// MakeHuman assets folder. Empty = default_makehuman_dir().
  std::filesystem::path makehuman_dir;
  BodyShape shape;
};

/// $OPENMOCAP_DATA/body/makehuman when OPENMOCAP_DATA is set, else
/// ../shared/data/body/makehuman relative to the current working directory.
std::filesystem::path default_makehuman_dir();

/// A body model: loaded assets (or code) that build instances of any shape.
/// Immutable after construction; build() is thread-safe.
class BodyModel {
 public:
  virtual ~BodyModel() = default;
  virtual BodyKind kind() const = 0;
  /// Builds the body for a shape (throws omc::Error on a bad shape or asset).
  virtual std::shared_ptr<const BodyInstance> build(const BodyShape& shape) const = 0;
  /// The shape given in BodyOptions.
  const BodyShape& default_shape() const { return default_shape_; }
  std::shared_ptr<const BodyInstance> build() const { return build(default_shape_); }

 protected:
  BodyShape default_shape_;
};

/// MakeHuman throws omc::Error naming the first missing asset file.
std::unique_ptr<BodyModel> make_body(BodyKind kind, const BodyOptions& options = {});
/// True when the MakeHuman assets the body needs exist in `dir`.
bool makehuman_available(const std::filesystem::path& dir = default_makehuman_dir());
/// MakeHuman when its assets are present (options.makehuman_dir or the
/// default), else the procedural body, which needs no files.
std::unique_ptr<BodyModel> make_default_body(const BodyOptions& options = {});

namespace detail {
/// Fills rest_normals, dominant joints, and renormalises/sorts weights.
void finish_instance(BodyInstance& body);
/// Area-weighted vertex normals.
void compute_normals(const std::vector<Vec3f>& vertices, const std::vector<std::array<int, 3>>& triangles,
                     std::vector<Vec3f>& normals);
}  // namespace detail

}  // namespace omc
