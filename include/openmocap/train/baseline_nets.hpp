#pragma once
// Learned baselines and ablations of the solver (libtorch; inference in
// libtorch too, no Eigen twin). The architecture name ("arch") is stored in
// the model card (extra.arch; absent = "openmocap", the shipped solver):
//
//   denoiser  Holden 2018 family: one MLP of residual dense blocks from the
//             centred corrupted markers (occluded ones set to 0) plus a
//             visibility channel to all joint positions, per-joint 6D world
//             rotations and all markers. No tokens, no alignment.
//   no-chain  ablation 1 (paper Table 2, "w/o marker-joint chain"): our marker
//             tokens with the learned occluded token, attention over the
//             markers only; joints regressed from the flattened marker
//             features by an MLP; markers from the marker tokens afterwards;
//             then Kabsch alignment + the unchanged RotationNet.
//   coupled   ablation 2 ("w/o decoupling"): one transformer (our position
//             net's tokens, depth + rot_depth blocks) from the centred,
//             unaligned markers to markers, joints and 6D world rotations.
//   neighbour-fill  the learned stage of the LocalMoCap / RoMo family: the
//             denoiser's network (same module and npz keys) on markers
//             completed first by the rigid-body + temporal neighbour fill
//             (baselines/neighbour_fill_net.hpp); no joint<->marker attention.
//
// npz keys: "<module>.<parameter path>" with modules "denoiser", "no_chain",
// "rotation", "coupled".
#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/train/nets.hpp"

namespace omc::train {

/// {"openmocap", "denoiser", "no-chain", "coupled", "neighbour-fill"}.
const std::vector<std::string>& known_archs();
/// Throws omc::Error("<where>: unknown architecture '...' (known: ...)").
void check_arch(const std::string& arch, const std::string& where);
/// The card's architecture (extra.arch, "openmocap" when absent); throws
/// omc::Error naming `file` when it is not a known one.
std::string card_arch(const ModelCard& card, const std::string& file);

/// Options of the baseline architectures (the transformer ones use
/// SolverConfig's width / depth / heads / mlp_ratio / rot_depth).
struct ArchOptions {
  int dense_width = 512;    ///< denoiser: width of the residual dense blocks
  int dense_blocks = 4;     ///< denoiser: number of residual blocks
  bool layer_norm = false;  ///< denoiser: LayerNorm before each block's Linear
  int head_hidden = 256;    ///< no-chain: hidden width of the joint MLP head
  Json to_json() const;
  static ArchOptions from_json(const Json& j);
};

/// x -> in(4K: markers zeroed where occluded, then K visibility flags);
/// x += relu(fc_i(norm_i(x))) per block; head -> [K*3 | J*3 | J*6].
struct DenoiserNetImpl : torch::nn::Module {
  DenoiserNetImpl(const SolverConfig& config, const ArchOptions& options);
  struct Output {
    torch::Tensor markers, joints, six;  ///< [B,K,3], [B,J,3] centred; [B,J,6] world orientation
  };
  Output forward(const torch::Tensor& markers, const torch::Tensor& visible);
  int K, J;
  bool layer_norm;
  torch::nn::Linear in{nullptr}, head{nullptr};
  torch::nn::ModuleList fcs{nullptr}, norms{nullptr};
};
TORCH_MODULE(DenoiserNet);

/// Marker tokens as PositionNet's (embed or occluded_token, + marker_id),
/// `depth` blocks over the K marker tokens only; joints = MLP(flatten(tokens)),
/// markers = marker_head(tokens) (+ input for visible ones, marker_residual).
struct NoChainNetImpl : torch::nn::Module {
  NoChainNetImpl(const SolverConfig& config, const ArchOptions& options);
  PositionNetImpl::Output forward(const torch::Tensor& markers, const torch::Tensor& visible);
  SolverConfig config;
  torch::nn::Linear embed_in{nullptr}, embed_out{nullptr}, marker_head{nullptr}, joint_fc1{nullptr},
      joint_fc2{nullptr};
  torch::Tensor marker_id, occluded_token;
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(NoChainNet);

/// PositionNet's tokens and heads with depth + rot_depth blocks, plus a 6D
/// head on the joint tokens (world orientation, no alignment).
struct CoupledNetImpl : torch::nn::Module {
  explicit CoupledNetImpl(const SolverConfig& config);
  struct Output {
    torch::Tensor markers, joints, six;
  };
  Output forward(const torch::Tensor& markers, const torch::Tensor& visible);
  SolverConfig config;
  torch::nn::Linear embed_in{nullptr}, embed_out{nullptr}, marker_head{nullptr}, joint_head{nullptr},
      rot_head{nullptr};
  torch::Tensor marker_id, occluded_token, joint_query;
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(CoupledNet);

/// One baseline architecture's networks.
struct ArchNets {
  std::string arch;  ///< denoiser | no-chain | coupled | neighbour-fill
  SolverConfig config;
  ArchOptions options;
  DenoiserNet denoiser{nullptr};
  NoChainNet no_chain{nullptr};
  RotationNet rotation{nullptr};  ///< no-chain only
  CoupledNet coupled{nullptr};

  /// (npz prefix, module) of the networks in use.
  std::vector<std::pair<std::string, torch::nn::Module*>> modules() const;
  std::vector<torch::Tensor> parameters() const;
  void train(bool on = true);

  struct Output {
    torch::Tensor markers;    ///< [B,K,3] centred frame
    torch::Tensor joints;     ///< [B,J,3] centred frame
    torch::Tensor rotations;  ///< [B,J,3,3] world orientation
  };
  /// Centred markers (invisible ones ignored) + visible [B,K] -> outputs. For
  /// no-chain the rotation net sees the detached, aligned position outputs
  /// (as stage "both" of the solver trainer).
  Output forward(const torch::Tensor& centred, const torch::Tensor& visible);
};
/// Throws omc::Error for "openmocap" (use make_nets) or an unknown arch.
ArchNets make_arch_nets(const std::string& arch, const SolverConfig& config, const ArchOptions& options = {});

struct ArchLoss {
  torch::Tensor total;  ///< m_occ + m_shift + 2 joints + w_vis m_clean + w_rot rot (cm, deg)
  double m_occ = 0, m_shift = 0, m_clean = 0, joints = 0, rot_deg = 0;
};
/// Targets centred like the predictions; weights [B,K] (1 where the marker
/// is occluded / visible and shifted / visible and clean).
ArchLoss arch_loss(const ArchNets::Output& pred, const torch::Tensor& gt_markers, const torch::Tensor& gt_joints,
                   const torch::Tensor& gt_rotations, const torch::Tensor& w_occ, const torch::Tensor& w_shift,
                   const torch::Tensor& w_clean, double w_vis, double w_rot);

/// World markers [B,K,3] + visible -> world markers, joints, rotations
/// (SolveOutput; six and alignment are left empty).
SolveOutput solve(ArchNets& nets, const torch::Tensor& markers, const torch::Tensor& visible);
/// The same on raw frames, as SolverModel::solve_batch (valid = at least one
/// usable marker); used by evaluation.
void solve_frames(ArchNets& nets, const Vec3f* markers, const std::uint8_t* visible, int frames,
                  std::vector<SolverModel::Output>& out);

NpzArchive export_arch_weights(const ArchNets& nets);
/// Writes dir/model.{npz,json}; sets card.config, extra.arch, extra.arch_options.
void save_arch_model(const std::filesystem::path& dir, const ArchNets& nets, ModelCard card);
/// Reads a baseline model; throws omc::Error naming the file for a missing or
/// misshapen parameter, an unknown arch or an "openmocap" card.
ArchNets load_arch_model(const std::filesystem::path& dir, ModelCard* card = nullptr);

}  // namespace omc::train
