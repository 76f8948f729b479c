#pragma once
// The solver networks in libtorch (training side), their losses, batched
// centring / alignment / augmentation, and export to the model files that
// omc::SolverModel (Eigen, no libtorch) reads. Parameter paths here are the
// npz keys: "position.blocks.0.qkv.weight" ...
//
// Pipeline (as in the paper, section 4):
//   world markers M1 + visible --centre_batch--> centred markers
//   --PositionNet--> all K markers + J joints (centred; add the centre back)
//   --align_batch (Kabsch predicted reference markers -> T-pose ones)-->
//   aligned markers + joints --RotationNet--> 6D per joint (aligned frame)
//   --> R_world = R_align^T * R_pred.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <string>

#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/rotation_features.hpp"

namespace omc::train {

/// A small architecture for CPU training on 2 cores (width 64, depth 4,
/// heads 4, mlp_ratio 2, rot_depth 2). SolverConfig's own defaults
/// (128 x 4 layers, 4 heads, mlp 2, rot_depth 3) are the full-size model.
void apply_cpu_preset(SolverConfig& config);

/// Pre-norm transformer block from fused ops:
/// x += proj(attention(norm1(x))); x += fc2(gelu_tanh(fc1(norm2(x)))),
/// with one qkv Linear (output split [q | k | v], heads contiguous).
struct BlockImpl : torch::nn::Module {
  BlockImpl(int width, int heads, int hidden);
  torch::Tensor forward(const torch::Tensor& x);  ///< [B, T, W]
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear qkv{nullptr}, proj{nullptr}, fc1{nullptr}, fc2{nullptr};
  int heads;
  /// Dropout on the two residual branches (attention and MLP outputs) while
  /// training; inference (and the Eigen path) never drops. Training-only, so
  /// not part of SolverConfig or the weights.
  double dropout = 0.0;
};
TORCH_MODULE(Block);

/// Sets BlockImpl::dropout of every block in `blocks`.
void set_block_dropout(torch::nn::ModuleList& blocks, double p);

// ---- building blocks shared by the solver and the baselines (baseline_nets.hpp) ----

/// `depth` Blocks of config's width, heads and mlp_ratio.
torch::nn::ModuleList make_blocks(const SolverConfig& config, int depth);
torch::Tensor run_blocks(torch::nn::ModuleList& blocks, torch::Tensor x);
/// b(gelu_tanh(a(x))): the two-layer point embedding of the token nets.
torch::Tensor embed_points(torch::nn::Linear& a, torch::nn::Linear& b, const torch::Tensor& x);
/// Registers the marker-token parameters on `m`, in this order (which fixes
/// the random initialisation): embed_in Linear(3, W), embed_out Linear(W, W),
/// marker_id [K, W] and occluded_token [W], both N(0, 0.02).
void register_marker_tokens(torch::nn::Module& m, const SolverConfig& config, torch::nn::Linear& embed_in,
                            torch::nn::Linear& embed_out, torch::Tensor& marker_id, torch::Tensor& occluded_token);
struct MarkerTokens {
  torch::Tensor x_in;    ///< [B, K, 3] the markers, 0 where not visible
  torch::Tensor tokens;  ///< [B, K, W] embed(x_in) or occluded_token, + marker_id
};
MarkerTokens marker_tokens(torch::nn::Linear& embed_in, torch::nn::Linear& embed_out,
                           const torch::Tensor& occluded_token, const torch::Tensor& marker_id,
                           const torch::Tensor& markers, const torch::Tensor& visible);
/// Every parameter of `m` into `a` as float32, keyed prefix + parameter path.
void add_module_weights(NpzArchive& a, const std::string& prefix, const torch::nn::Module& m);
/// The reverse; throws omc::Error naming `npz_file` and the key when one is
/// missing or has the wrong shape. Parameters whose path `keep` accepts are
/// left as they are (not read).
void load_module_weights(const NpzArchive& a, const std::string& prefix, torch::nn::Module& m,
                         const std::string& npz_file,
                         const std::function<bool(const std::string& path)>& keep = {});

/// Position solver. Tokens: per marker embed(position) + marker_id[k], or
/// occluded_token + marker_id[k] when the marker is not visible; then J
/// joint_query tokens. Full self-attention over the K + J tokens (the
/// marker-joint chain); heads read all markers and all joints.
struct PositionNetImpl : torch::nn::Module {
  explicit PositionNetImpl(const SolverConfig& config);
  struct Output {
    torch::Tensor markers;  ///< [B, K, 3], centred frame
    torch::Tensor joints;   ///< [B, J, 3], centred frame
  };
  /// markers [B, K, 3] centred (values of invisible markers are ignored);
  /// visible [B, K] bool (or any dtype, nonzero = visible).
  Output forward(const torch::Tensor& markers, const torch::Tensor& visible);

  SolverConfig config;
  torch::nn::Linear embed_in{nullptr}, embed_out{nullptr};
  torch::Tensor marker_id, occluded_token, joint_query;
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear marker_head{nullptr}, joint_head{nullptr};
};
TORCH_MODULE(PositionNet);

/// Rotation solver: tokens embed(aligned marker) + marker_id for all K
/// predicted markers, and J joint tokens joint_query (+ embed(aligned joint)
/// with use_joint_tokens); stacked attention; a 6D head on the joint tokens.
struct RotationNetImpl : torch::nn::Module {
  explicit RotationNetImpl(const SolverConfig& config);
  /// aligned markers [B, K, 3], aligned joints [B, J, 3] -> 6D [B, J, 6]
  /// (first two columns of the joint's world rotation in the aligned frame).
  torch::Tensor forward(const torch::Tensor& markers, const torch::Tensor& joints);
  /// The token inputs (solver/rotation_features.hpp): positions, or with
  /// config.rotation_relative the positions and their segment vectors.
  struct RotationInput {
    torch::Tensor markers;  ///< [B, K, marker_dim]
    torch::Tensor joints;   ///< [B, J, joint_dim]
  };
  RotationInput rotation_input(const torch::Tensor& markers, const torch::Tensor& joints) const;

  SolverConfig config;
  torch::Tensor parent_index, child_index, anchor_index;  ///< rotation_relative only (buffers)
  /// rotation_joint_markers only (buffers): [J, S] marker indices (padding 0)
  /// and [J, S, 1] 1 for a real marker, 0 for padding.
  torch::Tensor joint_marker_index, joint_marker_mask;
  torch::nn::Linear marker_embed_in{nullptr}, marker_embed_out{nullptr};
  torch::nn::Linear joint_embed_in{nullptr}, joint_embed_out{nullptr};
  torch::Tensor marker_id, joint_query;
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(RotationNet);

/// Both networks and their configuration.
struct SolverNets {
  SolverConfig config;
  PositionNet position{nullptr};
  RotationNet rotation{nullptr};
  /// All parameters of both nets (for the optimizer).
  std::vector<torch::Tensor> parameters() const;
  void train(bool on = true);
  void to(torch::Device device);
};
/// Freshly initialised networks (torch's default init; learned tokens N(0, 0.02)).
SolverNets make_nets(const SolverConfig& config);

// ---- losses -------------------------------------------------------------

struct PositionLoss {
  torch::Tensor total;    ///< occluded + visible + 2 * joints
  torch::Tensor occluded; ///< mean distance over occluded markers (0 when none)
  torch::Tensor visible;  ///< mean distance over visible (possibly shifted) markers
  torch::Tensor joints;   ///< mean distance over joints
};
/// L = L_occ + L_shift + joint_weight * L_J (Euclidean distances, metres).
/// Targets in the same frame as the predictions (centred).
PositionLoss position_loss(const PositionNetImpl::Output& pred, const torch::Tensor& gt_markers,
                           const torch::Tensor& gt_joints, const torch::Tensor& visible,
                           double joint_weight = 2.0);

/// 6D [.., 6] -> rotation matrices [.., 3, 3] (Gram-Schmidt; columns x, y,
/// z = x cross y), the semantics of omc::rotation_from_6d.
torch::Tensor rotation_from_6d(const torch::Tensor& six);
/// Geodesic angle (radians) between rotations [.., 3, 3], via atan2 (finite
/// gradient at 0).
torch::Tensor geodesic_angle(const torch::Tensor& A, const torch::Tensor& B);
/// Mean per-joint geodesic angle (radians) between rotation_from_6d(six)
/// [B, J, 6] and gt [B, J, 3, 3]; every joint weighs the same (no hierarchy).
torch::Tensor rotation_loss(const torch::Tensor& six, const torch::Tensor& gt_rotations);

// ---- centring, alignment, augmentation ----------------------------------

struct CentredBatch {
  torch::Tensor markers;  ///< [B, K, 3] centred; unusable markers set to 0
  torch::Tensor usable;   ///< [B, K] bool: visible and finite
  torch::Tensor centres;  ///< [B, 3] per-axis median of the usable markers
};
/// markers [B, K, 3] world, visible [B, K] (nonzero = visible). The centre is
/// omc::robust_centre, computed on the CPU; results on the input's device.
CentredBatch centre_batch(const torch::Tensor& markers, const torch::Tensor& visible);

struct Alignment {
  torch::Tensor R;  ///< [B, 3, 3]
  torch::Tensor t;  ///< [B, 3]; aligned = R p + t
};
/// Kabsch (omc::align_to_reference, double precision, no gradient) from the
/// reference markers of `markers` [B, K, 3] (world or centred: any frame) to
/// config.reference_markers().
Alignment align_batch(const torch::Tensor& markers, const SolverConfig& config);
/// points [B, N, 3] -> R p + t.
torch::Tensor apply_alignment(const Alignment& a, const torch::Tensor& points);
/// World rotations [B, J, 3, 3] -> the aligned frame (R_align * R), the
/// rotation net's targets.
torch::Tensor rotations_to_aligned(const Alignment& a, const torch::Tensor& world_rotations);

struct AugmentOptions {
  double max_translation_xy = 1.0;  ///< uniform in [-m, m] for X and Y (metres)
  double max_translation_z = 0.0;
};
/// Random rotation about Z (uniform angle) and translation, one per sample,
/// applied in place semantics to the returned tensors: positions [B, N, 3]
/// and rotations [B, J, 3, 3] (undefined tensors are passed through).
/// `input_markers` entries where !visible stay (0, 0, 0), as in shards.
struct AugmentBatch {
  torch::Tensor input_markers, visible, clean_markers, joints, rotations;
};
AugmentBatch augment_rotate_z(const AugmentBatch& batch, const AugmentOptions& options = {});

// ---- the whole pipeline on tensors ----------------------------------------

struct SolveOutput {
  torch::Tensor markers;    ///< [B, K, 3] world
  torch::Tensor joints;     ///< [B, J, 3] world
  torch::Tensor six;        ///< [B, J, 6] raw rotation-net output (aligned frame)
  torch::Tensor rotations;  ///< [B, J, 3, 3] world rotations
  torch::Tensor valid;      ///< [B] bool: at least one usable marker
  Alignment alignment;
};
/// World markers [B, K, 3] + visible [B, K] -> everything (what
/// SolverModel::solve computes in Eigen).
SolveOutput solve(SolverNets& nets, const torch::Tensor& markers, const torch::Tensor& visible);
/// SolverConfig::keep_visible_m on the position net's marker output: where
/// `usable` (nonzero) and |predicted - observed| < keep_m, the observed
/// marker; elsewhere the predicted one. Both [B, K, 3] in one frame; keep_m
/// <= 0 returns `predicted`.
torch::Tensor keep_visible(const torch::Tensor& predicted, const torch::Tensor& observed, const torch::Tensor& usable,
                           double keep_m);

// ---- model files -----------------------------------------------------------

/// Parameters of both nets as npz arrays (float32), keyed "position.<path>"
/// and "rotation.<path>".
NpzArchive export_weights(const SolverNets& nets);
/// Writes dir/model.npz + dir/model.json; card.config is set from nets.config.
void save_model(const std::filesystem::path& dir, const SolverNets& nets, ModelCard card);
/// Reads a model directory back into networks (to resume training).
SolverNets load_model(const std::filesystem::path& dir, ModelCard* card = nullptr);
/// The model in `dir` with more attention blocks: `grown` is its
/// architecture with a larger depth and / or rot_depth (all else equal). The
/// init's blocks and every other weight are loaded; the new blocks go after
/// them, before the final LayerNorm, with their output Linears (proj, fc2)
/// zero, so each starts as the identity and the grown nets compute exactly
/// what the init's did (then training uses the added capacity: the first
/// step's gradient reaches proj and fc2, and through them the rest).
/// Throws omc::Error when `grown` differs otherwise or has fewer blocks.
SolverNets load_grown_model(const std::filesystem::path& dir, const SolverConfig& grown);

}  // namespace omc::train
