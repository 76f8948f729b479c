#pragma once
// Private to the trainer: libtorch versions of the two solver networks with
// exactly the parameter names and maths of the Eigen inference
// (src/solver/solver_model.cpp): pre-norm blocks
//   x += proj(attn(LN1 x)); x += fc2(gelu_tanh(fc1(LN2 x)))
// with one qkv Linear split [q | k | v], heads contiguous inside each part.
// Parameter paths: "position.embed_in.weight", "position.blocks.0.qkv.bias",
// "rotation.head.weight", ... (model_config.hpp). Only this file and
// trainer*.cpp include torch.
#include <torch/torch.h>

#include "openmocap/core/npz.hpp"
#include "openmocap/solver/model_config.hpp"

namespace omc::train_detail {

struct BlockImpl : torch::nn::Module {
  BlockImpl(int width, int heads, int hidden);
  torch::Tensor forward(const torch::Tensor& x);  ///< [B, T, W]
  int heads;
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  torch::nn::Linear qkv{nullptr}, proj{nullptr}, fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Block);

struct PositionNetImpl : torch::nn::Module {
  explicit PositionNetImpl(const SolverConfig& c);
  /// centred [B, K, 3], visible [B, K] (float 0/1) -> markers [B, K, 3],
  /// joints [B, J, 3] in the centred frame.
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& centred, const torch::Tensor& visible);
  int K, J;
  bool marker_residual;
  torch::nn::Linear embed_in{nullptr}, embed_out{nullptr};
  torch::Tensor marker_id, occluded_token, joint_query;
  torch::nn::ModuleList blocks;
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear marker_head{nullptr}, joint_head{nullptr};
};
TORCH_MODULE(PositionNet);

struct RotationNetImpl : torch::nn::Module {
  explicit RotationNetImpl(const SolverConfig& c);
  /// aligned markers [B, K, 3], aligned joints [B, J, 3] -> raw 6D [B, J, 6].
  torch::Tensor forward(const torch::Tensor& markers, const torch::Tensor& joints);
  int K, J;
  bool use_joint_tokens;
  torch::nn::Linear marker_embed_in{nullptr}, marker_embed_out{nullptr};
  torch::nn::Linear joint_embed_in{nullptr}, joint_embed_out{nullptr};
  torch::Tensor marker_id, joint_query;
  torch::nn::ModuleList blocks;
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(RotationNet);

/// Both networks under the names "position" and "rotation".
struct SolverNetsImpl : torch::nn::Module {
  explicit SolverNetsImpl(const SolverConfig& c);
  PositionNet position{nullptr};
  RotationNet rotation{nullptr};
};
TORCH_MODULE(SolverNets);

/// Every parameter as float32 under its path (what SolverModel::from_weights reads).
NpzArchive export_weights(torch::nn::Module& module);
/// Copies weights from an archive (same names and shapes); throws omc::Error
/// naming the first missing or misshapen parameter.
void import_weights(torch::nn::Module& module, const NpzArchive& weights);

/// Gram-Schmidt of raw 6D [.., 6] (columns a = first 3, b = last 3) into
/// rotation matrices [.., 3, 3], as rotation_from_6d.
torch::Tensor rotation_from_6d(const torch::Tensor& six);

}  // namespace omc::train_detail
