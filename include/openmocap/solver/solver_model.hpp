#pragma once
// The run-time solver: PositionNet -> Kabsch alignment -> RotationNet, in
// Eigen (float, no libtorch), with the weights that train/ exports. This is
// what `solve` and `serve` use. The model is immutable and shared between
// threads; each thread owns a Workspace, reused across calls so the per-frame
// path does not allocate once the buffers have grown to the batch size.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "openmocap/core/rigid.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/rotation_features.hpp"
#include "openmocap/solver/segment_refine.hpp"

namespace omc {

namespace solver_detail {
using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowVecF = Eigen::Matrix<float, 1, Eigen::Dynamic>;
struct Linear {
  RowMatF W;  ///< [out, in] as torch stores it
  RowVecF b;  ///< [out]
};
struct LayerNorm {
  RowVecF g, b;
};
struct Block {
  LayerNorm norm1;
  Linear qkv, proj;
  LayerNorm norm2;
  Linear fc1, fc2;
};
struct PositionWeights {
  Linear embed_in, embed_out;
  RowMatF marker_id;   ///< [K, W]
  RowVecF occluded_token;  ///< [W]
  RowMatF joint_query;  ///< [J, W]
  std::vector<Block> blocks;
  LayerNorm norm;
  Linear marker_head, joint_head;
};
struct RotationWeights {
  Linear marker_embed_in, marker_embed_out;
  RowMatF marker_id;  ///< [K, W]
  Linear joint_embed_in, joint_embed_out;  ///< only with use_joint_tokens
  RowMatF joint_query;  ///< [J, W]
  std::vector<Block> blocks;
  LayerNorm norm;
  Linear head;  ///< [6, W]
};
}  // namespace solver_detail

/// SolveOptions::mirror_rotation: whether the rotation net also runs on the
/// mirror image of each solved frame.
enum class MirrorRotation {
  card,  ///< as the model card says (ModelCard::mirror_rotation)
  on,
  off,
};
/// "card" | "on" | "off" (command-line values); throws omc::Error otherwise.
MirrorRotation parse_mirror_rotation(const std::string& value);

/// Options of SolverModel::solve.
struct SolveOptions {
  /// Frames with fewer usable (visible and finite) markers are not solved
  /// and come back with valid = false.
  int min_visible = 1;
  /// Test-time mirror averaging: also solve the frame's left/right mirror
  /// image (x -> -x, each marker's data given to its mirror counterpart; the
  /// nets are trained on mirrored samples too), un-mirror that solution and
  /// average the two (joints, markers, rotations). About twice the cost of a
  /// plain solve, for a lower JOE and JPE (docs/RESULTS.md "Test-time mirror
  /// averaging"). Needs a model whose layout and skeleton have a complete
  /// left/right map (SolverModel::can_mirror).
  bool mirror_average = false;
  /// Test-time mirror averaging of the rotation net alone: the position net
  /// runs once, the rotation net also on the mirror image of the solved
  /// markers and joints, and the two rotations are averaged (joints and
  /// markers as solved). About 1.2x the time of a plain solve (the rotation
  /// net is 2 of the model's 8 blocks) for most of mirror_average's
  /// JOE gain (docs/RESULTS.md "Rotation mirror averaging"). on needs
  /// SolverModel::can_mirror, like mirror_average; with both, each of
  /// mirror_average's two solves averages its rotations.
  MirrorRotation mirror_rotation = MirrorRotation::card;
  /// Re-fit the rotations of the joints that the model card's
  /// "segment_refine" names to the solved points of their segments
  /// (solver/segment_refine.hpp), after the mirror averaging. A no-op for a
  /// card without it; off: the rotation net's rotations as they are.
  bool segment_refine = true;
};

/// The rotation S R S for the mirror S = diag(-1, 1, 1) (x -> -x): how a
/// world rotation of a mirrored pose maps back (w, x, y, z) -> (w, x, -y, -z).
Quat mirror_rotation_x(const Quat& q);

class SolverModel {
 public:
  /// Reads dir/model.npz and dir/model.json (write_model_files).
  static SolverModel load(const std::filesystem::path& dir);
  /// From a card and weights already in memory; throws omc::Error naming a
  /// missing or misshapen parameter.
  static SolverModel from_weights(const ModelCard& card, const NpzArchive& weights);

  const SolverConfig& config() const { return card_.config; }
  const ModelCard& card() const { return card_; }
  int num_markers() const { return card_.config.num_markers(); }
  int num_joints() const { return card_.config.num_joints(); }

  struct Output {
    std::vector<Vec3> joints;           ///< J world joint positions
    std::vector<Quat> joint_rotations;  ///< J world rotations (joint frame to world)
    std::vector<Vec3> markers;          ///< K world markers: filled and corrected
    RigidTransform alignment;           ///< world -> aligned (T-pose reference) frame
    Vec3 centre = Vec3::Zero();         ///< robust centre of the visible input
    int num_visible = 0;                ///< usable input markers
    /// False when the frame had too few usable markers: then joints and
    /// markers are 0, rotations identity, and nothing was run.
    bool valid = false;
  };
  /// Per-thread buffers.
  struct Workspace {
    solver_detail::RowMatF X, H, QKV, A, M, S, E, P;
    /// encode's last block when only some tokens come out (their stream,
    /// attention, scores, activations): sizes that never change between calls.
    solver_detail::RowMatF XQ, AQ, SQ, HQ, MQ;
    std::vector<double> scratch;
    std::vector<Vec3> pred_world, centres;
    std::vector<RigidTransform> align;
    std::vector<float> centred, pos_markers, pos_joints, al_markers, al_joints, six;
    std::vector<float> rot_marker_in, rot_joint_in;  ///< rotation_relative features
    std::vector<std::uint8_t> vis;
    std::vector<int> frame_index;
    // SolveOptions::mirror_average: the mirrored frames and their solutions.
    std::vector<Vec3f> mirror_markers;
    std::vector<std::uint8_t> mirror_visible;
    std::vector<Output> mirror_out;
  };

  /// One frame: K markers (world, metres) and K visibility flags (0/1). A
  /// marker that is non-finite is treated as missing.
  void solve(const Vec3f* markers, const std::uint8_t* visible, Output& out, Workspace& ws,
             const SolveOptions& options = {}) const;
  /// `frames` frames, markers[f * K + k]; out is resized to `frames`. The
  /// networks run on chunks of 16 frames at once (larger matrix products).
  void solve_batch(const Vec3f* markers, const std::uint8_t* visible, int frames,
                   std::vector<Output>& out, Workspace& ws, const SolveOptions& options = {}) const;

  /// True when every marker and joint has a left/right counterpart (the
  /// layout's mirror map and the CMU joint names): SolveOptions::mirror_average
  /// is available. Otherwise solving with it throws omc::Error.
  bool can_mirror() const { return !mirror_marker_.empty(); }
  /// Whether a solve with these options runs SolveOptions::mirror_rotation.
  bool mirrors_rotation(const SolveOptions& options) const {
    return options.mirror_rotation == MirrorRotation::on ||
           (options.mirror_rotation == MirrorRotation::card && card_.mirror_rotation);
  }
  /// The card's segment refinement (empty when the card has none).
  const SegmentRefiner& segment_refiner() const { return refiner_; }
  /// Local rotations from an Output's world rotations, given the parents.
  void local_rotations(const Output& out, std::vector<Quat>& local) const;

  // Network-level entry points (tests compare them with libtorch).
  /// centred: n*K*3 floats; visible: n*K (1 = use the position, 0 = the
  /// occluded token); outputs n*K*3 markers and n*J*3 joints, centred frame.
  void position_forward(const float* centred, const std::uint8_t* visible, int n,
                        float* markers_out, float* joints_out, Workspace& ws) const;
  /// aligned markers n*K*3, aligned joints n*J*3 -> n*J*6 raw 6D outputs.
  void rotation_forward(const float* aligned_markers, const float* aligned_joints, int n,
                        float* six_out, Workspace& ws) const;

 private:
  void solve_impl(const Vec3f* markers, const std::uint8_t* visible, int frames, Output* out,
                  Workspace& ws, const SolveOptions& options) const;
  void solve_mirror_averaged(const Vec3f* markers, const std::uint8_t* visible, int frames, Output* out,
                             Workspace& ws, const SolveOptions& options) const;
  void solve_frames(const Vec3f* markers, const std::uint8_t* visible, int frames, Output* out,
                    Workspace& ws, const SolveOptions& options) const;
  /// SolveOptions::mirror_rotation over the n solved frames of a solve_frames
  /// pass (ws.frame_index): averages out[].joint_rotations in place.
  void mirror_average_rotations(int n, Output* out, Workspace& ws) const;
  /// The stacked blocks over ws.X ([n*T, W]: n frames of T tokens) and the
  /// final norm; returns the normed tokens (a workspace buffer). With
  /// keep_from > 0 only tokens keep_from..T-1 of each frame come out
  /// ([n*(T-keep_from), W]): the last block then runs its queries, projection
  /// and MLP on those tokens alone (the others still give keys and values),
  /// the same numbers for a fraction of the cost.
  const solver_detail::RowMatF& encode(int n, int T, const std::vector<solver_detail::Block>& blocks,
              const solver_detail::LayerNorm& norm, Workspace& ws, int keep_from = 0) const;

  ModelCard card_;
  std::vector<Vec3> reference_;
  solver_detail::PositionWeights pos_;
  solver_detail::RotationWeights rot_;
  RotationFeatureLayout rot_features_;
  std::vector<int> mirror_marker_, mirror_joint_;  ///< empty: no complete left/right map
  SegmentRefiner refiner_;
};

}  // namespace omc
