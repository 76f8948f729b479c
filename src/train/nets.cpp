// libtorch side of the solver. The only translation unit of the module that
// includes torch (compiles slowly); the Eigen twin is src/solver/solver_model.cpp.
#include "openmocap/train/nets.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "openmocap/core/error.hpp"
#include "openmocap/solver/alignment.hpp"

namespace omc::train {

namespace nn = torch::nn;

void apply_cpu_preset(SolverConfig& c) {
  c.width = 64;
  c.depth = 4;
  c.heads = 4;
  c.mlp_ratio = 2;
  c.rot_depth = 2;
}

BlockImpl::BlockImpl(int W, int h, int hidden) : heads(h) {
  norm1 = register_module("norm1", nn::LayerNorm(nn::LayerNormOptions({W})));
  qkv = register_module("qkv", nn::Linear(W, 3 * W));
  proj = register_module("proj", nn::Linear(W, W));
  norm2 = register_module("norm2", nn::LayerNorm(nn::LayerNormOptions({W})));
  fc1 = register_module("fc1", nn::Linear(W, hidden));
  fc2 = register_module("fc2", nn::Linear(hidden, W));
}

torch::Tensor BlockImpl::forward(const torch::Tensor& x) {
  const auto B = x.size(0), T = x.size(1), W = x.size(2), d = W / heads;
  auto qkv_heads = qkv(norm1(x)).view({B, T, 3, heads, d}).permute({2, 0, 3, 1, 4});  // [3,B,H,T,d]
  auto q = qkv_heads[0], k = qkv_heads[1], v = qkv_heads[2];
  auto att = torch::softmax(torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(double(d))), -1);
  auto o = torch::matmul(att, v).transpose(1, 2).reshape({B, T, W});
  const bool drop = dropout > 0 && is_training();
  auto branch = [&](const torch::Tensor& residual) {
    return drop ? torch::dropout(residual, dropout, true) : residual;
  };
  auto y = x + branch(proj(o));
  return y + branch(fc2(torch::gelu(fc1(norm2(y)), "tanh")));
}

void set_block_dropout(nn::ModuleList& blocks, double p) {
  if (!(p >= 0 && p < 1)) throw Error(fmt::format("dropout must be in [0, 1), got {}", p));
  for (const auto& m : *blocks) m->as<BlockImpl>()->dropout = p;
}

nn::ModuleList make_blocks(const SolverConfig& c, int depth) {
  nn::ModuleList list;
  for (int i = 0; i < depth; ++i) list->push_back(Block(c.width, c.heads, c.mlp_ratio * c.width));
  return list;
}
torch::Tensor embed_points(nn::Linear& a, nn::Linear& b, const torch::Tensor& x) {
  return b(torch::gelu(a(x), "tanh"));
}
torch::Tensor run_blocks(nn::ModuleList& blocks, torch::Tensor x) {
  for (const auto& m : *blocks) x = m->as<BlockImpl>()->forward(x);
  return x;
}

void register_marker_tokens(nn::Module& m, const SolverConfig& c, nn::Linear& embed_in, nn::Linear& embed_out,
                            torch::Tensor& marker_id, torch::Tensor& occluded_token) {
  const int W = c.width, K = c.num_markers();
  embed_in = m.register_module("embed_in", nn::Linear(3, W));
  embed_out = m.register_module("embed_out", nn::Linear(W, W));
  marker_id = m.register_parameter("marker_id", torch::randn({K, W}) * 0.02);
  occluded_token = m.register_parameter("occluded_token", torch::randn({W}) * 0.02);
}

MarkerTokens marker_tokens(nn::Linear& embed_in, nn::Linear& embed_out, const torch::Tensor& occluded_token,
                           const torch::Tensor& marker_id, const torch::Tensor& markers, const torch::Tensor& visible) {
  const auto B = markers.size(0), K = markers.size(1), W = marker_id.size(1);
  auto vis = visible.to(torch::kBool).unsqueeze(-1);  // [B,K,1]
  MarkerTokens t;
  t.x_in = torch::where(vis, markers, torch::zeros_like(markers));
  auto pos = embed_points(embed_in, embed_out, t.x_in);  // [B,K,W]
  t.tokens = torch::where(vis, pos, occluded_token.view({1, 1, W}).expand({B, K, W})) + marker_id;
  return t;
}

void add_module_weights(NpzArchive& a, const std::string& prefix, const nn::Module& m) {
  for (const auto& p : m.named_parameters(true)) {
    auto t = p.value().detach().to(torch::kCPU, torch::kFloat).contiguous();
    std::vector<size_t> shape(t.sizes().begin(), t.sizes().end());
    a[prefix + p.key()] = NpyArray::from_floats(shape, t.data_ptr<float>());
  }
}

void load_module_weights(const NpzArchive& a, const std::string& prefix, nn::Module& m, const std::string& npz,
                         const std::function<bool(const std::string&)>& keep) {
  torch::NoGradGuard ng;
  for (auto& p : m.named_parameters(true)) {
    if (keep && keep(p.key())) continue;
    auto it = a.find(prefix + p.key());
    if (it == a.end()) throw Error::in_file(npz, "missing parameter '" + prefix + p.key() + "'");
    std::vector<int64_t> shape(it->second.shape.begin(), it->second.shape.end());
    auto v = it->second.to_floats();
    auto t = torch::from_blob(v.data(), shape, torch::kFloat).clone();
    if (t.sizes() != p.value().sizes())
      throw Error::in_file(npz, "parameter '" + prefix + p.key() + "' has the wrong shape");
    p.value().copy_(t);
  }
}

PositionNetImpl::PositionNetImpl(const SolverConfig& c) : config(c) {
  c.validate();
  const int W = c.width, J = c.num_joints();
  register_marker_tokens(*this, c, embed_in, embed_out, marker_id, occluded_token);
  joint_query = register_parameter("joint_query", torch::randn({J, W}) * 0.02);
  blocks = register_module("blocks", make_blocks(c, c.depth));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({W})));
  marker_head = register_module("marker_head", nn::Linear(W, 3));
  joint_head = register_module("joint_head", nn::Linear(W, 3));
}

PositionNetImpl::Output PositionNetImpl::forward(const torch::Tensor& markers,
                                                 const torch::Tensor& visible) {
  const auto B = markers.size(0), K = markers.size(1);
  const auto J = joint_query.size(0), W = joint_query.size(1);
  const MarkerTokens t = marker_tokens(embed_in, embed_out, occluded_token, marker_id, markers, visible);
  auto x = torch::cat({t.tokens, joint_query.unsqueeze(0).expand({B, J, W})}, 1);
  x = norm(run_blocks(blocks, x));
  auto m = marker_head(x.slice(1, 0, K));
  if (config.marker_residual) m = m + t.x_in;
  return {m, joint_head(x.slice(1, K, K + J))};
}

RotationNetImpl::RotationNetImpl(const SolverConfig& c) : config(c) {
  c.validate();
  const int W = c.width, K = c.num_markers(), J = c.num_joints();
  const RotationFeatureLayout f = rotation_feature_layout(c);
  if (f.relative) {
    auto idx = [](const std::vector<int>& v) {
      return torch::tensor(std::vector<int64_t>(v.begin(), v.end()), torch::kLong);
    };
    parent_index = register_buffer("parent_index", idx(f.parent));
    child_index = register_buffer("child_index", idx(f.children).view({J, f.max_children}));
    anchor_index = register_buffer("anchor_index", idx(f.anchor));
    if (f.max_joint_markers > 0) {
      std::vector<int> index(f.joint_markers.size());
      std::vector<float> mask(f.joint_markers.size());
      for (size_t i = 0; i < index.size(); ++i) {
        index[i] = std::max(f.joint_markers[i], 0);
        mask[i] = f.joint_markers[i] >= 0 ? 1.0f : 0.0f;
      }
      joint_marker_index = register_buffer("joint_marker_index", idx(index).view({J, f.max_joint_markers}));
      joint_marker_mask = register_buffer("joint_marker_mask", torch::tensor(mask).view({J, f.max_joint_markers, 1}));
    }
  }
  marker_embed_in = register_module("marker_embed_in", nn::Linear(f.marker_dim, W));
  marker_embed_out = register_module("marker_embed_out", nn::Linear(W, W));
  marker_id = register_parameter("marker_id", torch::randn({K, W}) * 0.02);
  if (c.use_joint_tokens) {
    joint_embed_in = register_module("joint_embed_in", nn::Linear(f.joint_dim, W));
    joint_embed_out = register_module("joint_embed_out", nn::Linear(W, W));
  }
  joint_query = register_parameter("joint_query", torch::randn({J, W}) * 0.02);
  blocks = register_module("blocks", make_blocks(c, c.rot_depth));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({W})));
  head = register_module("head", nn::Linear(W, 6));
}

torch::Tensor RotationNetImpl::forward(const torch::Tensor& markers, const torch::Tensor& joints) {
  const auto B = markers.size(0), K = markers.size(1);
  const auto J = joint_query.size(0), W = joint_query.size(1);
  const RotationInput in = rotation_input(markers, joints);
  auto mt = embed_points(marker_embed_in, marker_embed_out, in.markers) + marker_id;
  torch::Tensor jt = joint_query.unsqueeze(0).expand({B, J, W});
  if (config.use_joint_tokens) jt = jt + embed_points(joint_embed_in, joint_embed_out, in.joints);
  auto x = norm(run_blocks(blocks, torch::cat({mt, jt}, 1)));
  return head(x.slice(1, K, K + J));
}

RotationNetImpl::RotationInput RotationNetImpl::rotation_input(const torch::Tensor& markers,
                                                              const torch::Tensor& joints) const {
  if (!config.rotation_relative) return {markers, joints};
  const auto J = joints.size(1);
  auto parent = joints.index_select(1, parent_index);
  auto children = joints.index_select(1, child_index.view({-1})).view({joints.size(0), J, -1, 3});
  auto child_vectors = (children - joints.unsqueeze(2)).flatten(2);  // [B,J,3C]
  auto anchors = joints.index_select(1, anchor_index);
  std::vector<torch::Tensor> joint_parts = {joints, joints - parent, child_vectors};
  if (joint_marker_index.defined()) {
    auto on = markers.index_select(1, joint_marker_index.view({-1})).view({joints.size(0), J, -1, 3});
    joint_parts.push_back(((on - joints.unsqueeze(2)) * joint_marker_mask.to(markers.scalar_type())).flatten(2));
  }
  return {torch::cat({markers, markers - anchors}, -1), torch::cat(joint_parts, -1)};
}

std::vector<torch::Tensor> SolverNets::parameters() const {
  auto p = position->parameters();
  auto r = rotation->parameters();
  p.insert(p.end(), r.begin(), r.end());
  return p;
}
void SolverNets::train(bool on) {
  position->train(on);
  rotation->train(on);
}
void SolverNets::to(torch::Device device) {
  position->to(device);
  rotation->to(device);
}

SolverNets make_nets(const SolverConfig& config) {
  SolverNets n;
  n.config = config;
  n.position = PositionNet(config);
  n.rotation = RotationNet(config);
  return n;
}

// ---- losses ----

PositionLoss position_loss(const PositionNetImpl::Output& pred, const torch::Tensor& gt_markers,
                           const torch::Tensor& gt_joints, const torch::Tensor& visible,
                           double joint_weight) {
  auto dm = (pred.markers - gt_markers).norm(2, -1);  // [B,K]
  auto vis = visible.to(torch::kBool).to(dm.scalar_type());
  auto occ = 1.0 - vis;
  PositionLoss l;
  l.occluded = (dm * occ).sum() / occ.sum().clamp_min(1.0);
  l.visible = (dm * vis).sum() / vis.sum().clamp_min(1.0);
  l.joints = (pred.joints - gt_joints).norm(2, -1).mean();
  l.total = l.occluded + l.visible + joint_weight * l.joints;
  return l;
}

torch::Tensor rotation_from_6d(const torch::Tensor& six) {
  auto a = six.slice(-1, 0, 3), b = six.slice(-1, 3, 6);
  auto x = a / a.norm(2, -1, true).clamp_min(1e-8);
  auto y = b - (x * b).sum(-1, true) * x;
  y = y / y.norm(2, -1, true).clamp_min(1e-8);
  auto z = torch::cross(x, y, -1);
  return torch::stack({x, y, z}, -1);  // columns
}

torch::Tensor geodesic_angle(const torch::Tensor& A, const torch::Tensor& B) {
  auto M = torch::matmul(A.transpose(-2, -1), B);
  auto m = [&](int i, int j) { return M.select(-2, i).select(-1, j); };
  auto c = (m(0, 0) + m(1, 1) + m(2, 2) - 1.0) * 0.5;
  auto s = torch::stack({m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)}, -1);
  auto sn = 0.5 * torch::sqrt((s * s).sum(-1) + 1e-12);
  return torch::atan2(sn, c);
}

torch::Tensor rotation_loss(const torch::Tensor& six, const torch::Tensor& gt) {
  return geodesic_angle(rotation_from_6d(six), gt).mean();
}

// ---- centring, alignment, augmentation ----

CentredBatch centre_batch(const torch::Tensor& markers, const torch::Tensor& visible) {
  auto dev = markers.device();
  auto m = markers.detach().to(torch::kCPU, torch::kFloat).contiguous();
  auto v = visible.detach().to(torch::kCPU).ne(0).to(torch::kUInt8).contiguous();
  const auto B = m.size(0), K = m.size(1);
  auto centres = torch::zeros({B, 3}, torch::kFloat);
  auto usable = torch::zeros({B, K}, torch::kBool);
  auto mp = reinterpret_cast<const Vec3f*>(m.data_ptr<float>());
  auto vp = v.data_ptr<std::uint8_t>();
  auto cp = centres.data_ptr<float>();
  auto up = usable.data_ptr<bool>();
  std::vector<double> scratch(static_cast<size_t>(K));
  for (int64_t b = 0; b < B; ++b) {
    Vec3 c;
    robust_centre(mp + b * K, vp + b * K, static_cast<int>(K), c, scratch.data());
    for (int a = 0; a < 3; ++a) cp[b * 3 + a] = static_cast<float>(c[a]);
    for (int64_t k = 0; k < K; ++k) up[b * K + k] = marker_usable(mp[b * K + k], vp[b * K + k]);
  }
  CentredBatch out;
  out.usable = usable.to(dev);
  out.centres = centres.to(dev);
  auto cm = markers - out.centres.unsqueeze(1).to(markers.scalar_type());
  out.markers = torch::where(out.usable.unsqueeze(-1), cm, torch::zeros_like(cm));
  return out;
}

Alignment align_batch(const torch::Tensor& markers, const SolverConfig& config) {
  auto dev = markers.device();
  auto m = markers.detach().to(torch::kCPU, torch::kDouble).contiguous();
  const auto B = m.size(0), K = m.size(1);
  if (K != config.num_markers()) throw Error("align_batch: markers tensor has the wrong K");
  auto ref = config.reference_markers();
  auto R = torch::empty({B, 3, 3}, torch::kDouble), t = torch::empty({B, 3}, torch::kDouble);
  const double* mp = m.data_ptr<double>();
  double *Rp = R.data_ptr<double>(), *tp = t.data_ptr<double>();
  std::vector<Vec3> pts(static_cast<size_t>(K));
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t k = 0; k < K; ++k)
      pts[k] = Vec3(mp[(b * K + k) * 3], mp[(b * K + k) * 3 + 1], mp[(b * K + k) * 3 + 2]);
    auto T = align_to_reference(pts, config.reference_indices, ref);
    for (int i = 0; i < 3; ++i) {
      tp[b * 3 + i] = T.t[i];
      for (int j = 0; j < 3; ++j) Rp[b * 9 + i * 3 + j] = T.R(i, j);
    }
  }
  auto st = markers.scalar_type();
  return {R.to(dev, st), t.to(dev, st)};
}

torch::Tensor apply_alignment(const Alignment& a, const torch::Tensor& p) {
  return torch::matmul(p, a.R.transpose(-2, -1)) + a.t.unsqueeze(1);
}

torch::Tensor rotations_to_aligned(const Alignment& a, const torch::Tensor& world) {
  return torch::matmul(a.R.unsqueeze(1), world);
}

AugmentBatch augment_rotate_z(const AugmentBatch& in, const AugmentOptions& o) {
  auto ref = in.input_markers.defined() ? in.input_markers : in.joints;
  const auto B = ref.size(0);
  auto opts = ref.options();
  auto ang = torch::rand({B}, opts) * (2.0 * M_PI);
  auto c = torch::cos(ang), s = torch::sin(ang), z = torch::zeros_like(ang), one = torch::ones_like(ang);
  auto R = torch::stack({c, -s, z, s, c, z, z, z, one}, -1).view({B, 3, 3});
  auto t = torch::stack({(torch::rand({B}, opts) * 2 - 1) * o.max_translation_xy,
                         (torch::rand({B}, opts) * 2 - 1) * o.max_translation_xy,
                         (torch::rand({B}, opts) * 2 - 1) * o.max_translation_z}, -1);
  Alignment a{R, t};
  AugmentBatch out = in;
  auto move = [&](const torch::Tensor& p) { return p.defined() ? apply_alignment(a, p) : p; };
  out.clean_markers = move(in.clean_markers);
  out.joints = move(in.joints);
  if (in.input_markers.defined()) {
    auto m = move(in.input_markers);
    if (in.visible.defined())
      m = torch::where(in.visible.ne(0).unsqueeze(-1), m, torch::zeros_like(m));
    out.input_markers = m;
  }
  if (in.rotations.defined()) out.rotations = rotations_to_aligned(a, in.rotations);
  return out;
}

// ---- whole pipeline ----

SolveOutput solve(SolverNets& nets, const torch::Tensor& markers, const torch::Tensor& visible) {
  SolveOutput o;
  auto cb = centre_batch(markers, visible);
  o.valid = cb.usable.any(1);
  auto pos = nets.position->forward(cb.markers, cb.usable);
  auto c = cb.centres.unsqueeze(1);
  o.markers = keep_visible(pos.markers, cb.markers, cb.usable, nets.config.keep_visible_m) + c;
  o.joints = pos.joints + c;
  o.alignment = align_batch(o.markers, nets.config);
  o.six = nets.rotation->forward(apply_alignment(o.alignment, o.markers),
                                 apply_alignment(o.alignment, o.joints));
  o.rotations = torch::matmul(o.alignment.R.transpose(-2, -1).unsqueeze(1), rotation_from_6d(o.six));
  return o;
}

torch::Tensor keep_visible(const torch::Tensor& predicted, const torch::Tensor& observed, const torch::Tensor& usable,
                           double keep_m) {
  if (keep_m <= 0) return predicted;
  auto keep = usable.to(torch::kBool) & ((predicted - observed).norm(2, -1) < keep_m);
  return torch::where(keep.unsqueeze(-1), observed, predicted);
}

// ---- model files ----

NpzArchive export_weights(const SolverNets& nets) {
  NpzArchive a;
  add_module_weights(a, "position.", *nets.position);
  add_module_weights(a, "rotation.", *nets.rotation);
  return a;
}

void save_model(const std::filesystem::path& dir, const SolverNets& nets, ModelCard card) {
  card.config = nets.config;
  write_model_files(dir, card, export_weights(nets));
}

SolverNets load_model(const std::filesystem::path& dir, ModelCard* card_out) {
  auto files = read_model_files(dir);
  auto nets = make_nets(files.card.config);
  const std::string npz = model_weights_path(dir).string();
  load_module_weights(files.weights, "position.", *nets.position, npz);
  load_module_weights(files.weights, "rotation.", *nets.rotation, npz);
  if (card_out) *card_out = files.card;
  return nets;
}

namespace {
/// Index of the block a parameter path "blocks.N.xxx" belongs to, else -1.
int block_index(const std::string& path) {
  if (path.rfind("blocks.", 0) != 0) return -1;
  return std::stoi(path.substr(7));
}
/// Zeroes the output Linears of blocks [first, end) so they add nothing.
void zero_block_outputs(nn::ModuleList& blocks, int first) {
  torch::NoGradGuard ng;
  for (size_t i = size_t(first); i < blocks->size(); ++i) {
    auto* b = blocks[i]->as<BlockImpl>();
    for (auto* lin : {&b->proj, &b->fc2}) {
      (*lin)->weight.zero_();
      (*lin)->bias.zero_();
    }
  }
}
}  // namespace

SolverNets load_grown_model(const std::filesystem::path& dir, const SolverConfig& grown) {
  auto files = read_model_files(dir);
  const std::string npz = model_weights_path(dir).string();
  const SolverConfig& init = files.card.config;
  SolverConfig same = grown;
  same.depth = init.depth;
  same.rot_depth = init.rot_depth;
  same.keep_visible_m = init.keep_visible_m;
  if (same.to_json() != init.to_json())
    throw Error::in_file(model_card_path(dir).string(),
                         "growing a model changes only its depth and rot_depth; the rest of the architecture differs");
  if (grown.depth < init.depth || grown.rot_depth < init.rot_depth)
    throw Error::in_file(model_card_path(dir).string(),
                         fmt::format("cannot shrink a model (depth {} -> {}, rot_depth {} -> {})", init.depth,
                                     grown.depth, init.rot_depth, grown.rot_depth));
  auto nets = make_nets(grown);
  auto added = [](int first) { return [first](const std::string& path) { return block_index(path) >= first; }; };
  load_module_weights(files.weights, "position.", *nets.position, npz, added(init.depth));
  load_module_weights(files.weights, "rotation.", *nets.rotation, npz, added(init.rot_depth));
  zero_block_outputs(nets.position->blocks, init.depth);
  zero_block_outputs(nets.rotation->blocks, init.rot_depth);
  return nets;
}

}  // namespace omc::train
