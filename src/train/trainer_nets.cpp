// libtorch solver networks of the trainer; see trainer_nets.hpp.
#include "trainer_nets.hpp"

#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc::train_detail {

namespace {

torch::Tensor gelu_tanh(const torch::Tensor& x) { return torch::gelu(x, "tanh"); }

torch::nn::LayerNorm make_norm(int width) {
  return torch::nn::LayerNorm(torch::nn::LayerNormOptions({width}).eps(1e-5));
}

torch::Tensor small_normal(std::vector<int64_t> shape) { return torch::randn(shape) * 0.02; }

}  // namespace

BlockImpl::BlockImpl(int width, int heads_, int hidden) : heads(heads_) {
  norm1 = register_module("norm1", make_norm(width));
  qkv = register_module("qkv", torch::nn::Linear(width, 3 * width));
  proj = register_module("proj", torch::nn::Linear(width, width));
  norm2 = register_module("norm2", make_norm(width));
  fc1 = register_module("fc1", torch::nn::Linear(width, hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, width));
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x) {
  const int64_t B = x.size(0), T = x.size(1), W = x.size(2), d = W / heads;
  auto h = qkv->forward(norm1->forward(x));                      // [B, T, 3W]
  auto parts = h.view({B, T, 3, heads, d}).permute({2, 0, 3, 1, 4});  // [3, B, H, T, d]
  auto q = parts[0], k = parts[1], v = parts[2];
  auto s = torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(d)));
  auto a = torch::matmul(torch::softmax(s, -1), v);              // [B, H, T, d]
  a = a.permute({0, 2, 1, 3}).reshape({B, T, W});
  auto y = x + proj->forward(a);
  return y + fc2->forward(gelu_tanh(fc1->forward(norm2->forward(y))));
}

PositionNetImpl::PositionNetImpl(const SolverConfig& c)
    : K(c.num_markers()), J(c.num_joints()), marker_residual(c.marker_residual) {
  const int W = c.width, Hd = c.mlp_ratio * c.width;
  embed_in = register_module("embed_in", torch::nn::Linear(3, W));
  embed_out = register_module("embed_out", torch::nn::Linear(W, W));
  marker_id = register_parameter("marker_id", small_normal({K, W}));
  occluded_token = register_parameter("occluded_token", small_normal({W}));
  joint_query = register_parameter("joint_query", small_normal({J, W}));
  for (int i = 0; i < c.depth; ++i) blocks->push_back(Block(W, c.heads, Hd));
  register_module("blocks", blocks);
  norm = register_module("norm", make_norm(W));
  marker_head = register_module("marker_head", torch::nn::Linear(W, 3));
  joint_head = register_module("joint_head", torch::nn::Linear(W, 3));
  torch::NoGradGuard ng;
  marker_head->weight.mul_(0.1);
  marker_head->bias.zero_();
}

std::pair<torch::Tensor, torch::Tensor> PositionNetImpl::forward(const torch::Tensor& centred,
                                                                 const torch::Tensor& visible) {
  const int64_t B = centred.size(0);
  auto e = embed_out->forward(gelu_tanh(embed_in->forward(centred)));  // [B, K, W]
  auto vis = visible.unsqueeze(-1);                                    // [B, K, 1]
  auto mk = vis * e + (1 - vis) * occluded_token + marker_id;
  auto jt = joint_query.unsqueeze(0).expand({B, J, joint_query.size(1)});
  auto x = torch::cat({mk, jt}, 1);
  for (auto& b : *blocks) x = b->as<Block>()->forward(x);
  x = norm->forward(x);
  auto markers = marker_head->forward(x.slice(1, 0, K));
  if (marker_residual) markers = markers + vis * centred;
  auto joints = joint_head->forward(x.slice(1, K, K + J));
  return {markers, joints};
}

RotationNetImpl::RotationNetImpl(const SolverConfig& c)
    : K(c.num_markers()), J(c.num_joints()), use_joint_tokens(c.use_joint_tokens) {
  const int W = c.width, Hd = c.mlp_ratio * c.width;
  marker_embed_in = register_module("marker_embed_in", torch::nn::Linear(3, W));
  marker_embed_out = register_module("marker_embed_out", torch::nn::Linear(W, W));
  marker_id = register_parameter("marker_id", small_normal({K, W}));
  if (use_joint_tokens) {
    joint_embed_in = register_module("joint_embed_in", torch::nn::Linear(3, W));
    joint_embed_out = register_module("joint_embed_out", torch::nn::Linear(W, W));
  }
  joint_query = register_parameter("joint_query", small_normal({J, W}));
  for (int i = 0; i < c.rot_depth; ++i) blocks->push_back(Block(W, c.heads, Hd));
  register_module("blocks", blocks);
  norm = register_module("norm", make_norm(W));
  head = register_module("head", torch::nn::Linear(W, 6));
  // Start near the identity: 6D (1,0,0, 0,1,0).
  torch::NoGradGuard ng;
  head->weight.mul_(0.1);
  head->bias.copy_(torch::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f}));
}

torch::Tensor RotationNetImpl::forward(const torch::Tensor& markers, const torch::Tensor& joints) {
  const int64_t B = markers.size(0);
  auto mk = marker_embed_out->forward(gelu_tanh(marker_embed_in->forward(markers))) + marker_id;
  torch::Tensor jt;
  if (use_joint_tokens)
    jt = joint_embed_out->forward(gelu_tanh(joint_embed_in->forward(joints))) + joint_query;
  else
    jt = joint_query.unsqueeze(0).expand({B, J, joint_query.size(1)});
  auto x = torch::cat({mk, jt}, 1);
  for (auto& b : *blocks) x = b->as<Block>()->forward(x);
  x = norm->forward(x);
  return head->forward(x.slice(1, K, K + J));
}

SolverNetsImpl::SolverNetsImpl(const SolverConfig& c) {
  position = register_module("position", PositionNet(c));
  rotation = register_module("rotation", RotationNet(c));
}

NpzArchive export_weights(torch::nn::Module& module) {
  NpzArchive out;
  for (const auto& p : module.named_parameters(true)) {
    auto t = p.value().detach().to(torch::kCPU, torch::kFloat32).contiguous();
    std::vector<std::size_t> shape(t.sizes().begin(), t.sizes().end());
    out[p.key()] = NpyArray::from_floats(shape, t.data_ptr<float>());
  }
  return out;
}

void import_weights(torch::nn::Module& module, const NpzArchive& weights) {
  torch::NoGradGuard ng;
  for (auto& p : module.named_parameters(true)) {
    auto it = weights.find(p.key());
    if (it == weights.end()) throw Error("weights: missing parameter '" + p.key() + "'");
    std::vector<std::size_t> shape(p.value().sizes().begin(), p.value().sizes().end());
    if (it->second.shape != shape) throw Error("weights: parameter '" + p.key() + "' has another shape");
    auto v = it->second.to_floats();
    auto src = torch::from_blob(v.data(), p.value().sizes(), torch::kFloat32);
    p.value().copy_(src);
  }
}

torch::Tensor rotation_from_6d(const torch::Tensor& six) {
  auto a = six.slice(-1, 0, 3), b = six.slice(-1, 3, 6);
  auto x = a / a.norm(2, -1, true).clamp_min(1e-8);
  auto y = b - (x * b).sum(-1, true) * x;
  y = y / y.norm(2, -1, true).clamp_min(1e-8);
  auto z = torch::cross(x, y, -1);
  return torch::stack({x, y, z}, -1);  // columns x, y, z
}

}  // namespace omc::train_detail
