// Baseline / ablation networks (train/baseline_nets.hpp).
#include "openmocap/train/baseline_nets.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc::train {

namespace nn = torch::nn;

const std::vector<std::string>& known_archs() {
  static const std::vector<std::string> a = {"openmocap", "denoiser", "no-chain", "coupled", "neighbour-fill"};
  return a;
}

void check_arch(const std::string& arch, const std::string& where) {
  const auto& a = known_archs();
  if (std::find(a.begin(), a.end(), arch) == a.end())
    throw Error(fmt::format("{}: unknown architecture '{}' (known: {})", where, arch, fmt::join(a, ", ")));
}

std::string card_arch(const ModelCard& card, const std::string& file) {
  std::string arch = "openmocap";
  if (card.extra.is_object() && card.extra.contains("arch")) {
    if (!card.extra["arch"].is_string()) throw Error::in_file(file, "extra.arch is not a string");
    arch = card.extra["arch"].get<std::string>();
  }
  const auto& a = known_archs();
  if (std::find(a.begin(), a.end(), arch) == a.end())
    throw Error::in_file(file, fmt::format("unknown architecture '{}' in extra.arch (known: {})", arch,
                                           fmt::join(a, ", ")));
  return arch;
}

Json ArchOptions::to_json() const {
  return Json{{"dense_width", dense_width},
              {"dense_blocks", dense_blocks},
              {"layer_norm", layer_norm},
              {"head_hidden", head_hidden}};
}
ArchOptions ArchOptions::from_json(const Json& j) {
  ArchOptions o;
  if (!j.is_object()) return o;
  o.dense_width = j.value("dense_width", o.dense_width);
  o.dense_blocks = j.value("dense_blocks", o.dense_blocks);
  o.layer_norm = j.value("layer_norm", o.layer_norm);
  o.head_hidden = j.value("head_hidden", o.head_hidden);
  if (o.dense_width <= 0 || o.dense_blocks < 0 || o.head_hidden <= 0)
    throw Error("arch_options: dense_width and head_hidden must be positive, dense_blocks >= 0");
  return o;
}

// ---- denoiser ----

DenoiserNetImpl::DenoiserNetImpl(const SolverConfig& c, const ArchOptions& o)
    : K(c.num_markers()), J(c.num_joints()), layer_norm(o.layer_norm) {
  c.validate();
  const int W = o.dense_width;
  in = register_module("in", nn::Linear(4 * K, W));
  fcs = register_module("fcs", nn::ModuleList());
  norms = register_module("norms", nn::ModuleList());
  for (int i = 0; i < o.dense_blocks; ++i) {
    fcs->push_back(nn::Linear(W, W));
    if (layer_norm) norms->push_back(nn::LayerNorm(nn::LayerNormOptions({W})));
  }
  head = register_module("head", nn::Linear(W, 3 * K + 3 * J + 6 * J));
}

DenoiserNetImpl::Output DenoiserNetImpl::forward(const torch::Tensor& markers, const torch::Tensor& visible) {
  const auto B = markers.size(0);
  auto vis = visible.to(torch::kBool);
  auto x_in = torch::where(vis.unsqueeze(-1), markers, torch::zeros_like(markers));
  auto x = in(torch::cat({x_in.reshape({B, 3 * K}), vis.to(markers.scalar_type())}, 1));
  for (size_t i = 0; i < fcs->size(); ++i) {
    auto h = layer_norm ? norms[i]->as<nn::LayerNormImpl>()->forward(x) : x;
    x = x + torch::relu(fcs[i]->as<nn::LinearImpl>()->forward(h));
  }
  auto y = head(torch::relu(x));
  Output o;
  o.markers = y.slice(1, 0, 3 * K).reshape({B, K, 3});
  o.joints = y.slice(1, 3 * K, 3 * K + 3 * J).reshape({B, J, 3});
  o.six = y.slice(1, 3 * K + 3 * J, 3 * K + 9 * J).reshape({B, J, 6});
  return o;
}

// ---- no-chain ----

NoChainNetImpl::NoChainNetImpl(const SolverConfig& c, const ArchOptions& o) : config(c) {
  c.validate();
  const int W = c.width, K = c.num_markers(), J = c.num_joints();
  register_marker_tokens(*this, c, embed_in, embed_out, marker_id, occluded_token);
  blocks = register_module("blocks", make_blocks(c, c.depth));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({W})));
  marker_head = register_module("marker_head", nn::Linear(W, 3));
  joint_fc1 = register_module("joint_fc1", nn::Linear(K * W, o.head_hidden));
  joint_fc2 = register_module("joint_fc2", nn::Linear(o.head_hidden, 3 * J));
}

PositionNetImpl::Output NoChainNetImpl::forward(const torch::Tensor& markers, const torch::Tensor& visible) {
  const auto B = markers.size(0);
  const MarkerTokens t = marker_tokens(embed_in, embed_out, occluded_token, marker_id, markers, visible);
  auto x = norm(run_blocks(blocks, t.tokens));
  auto j = joint_fc2(torch::gelu(joint_fc1(x.reshape({B, -1})), "tanh")).reshape({B, -1, 3});
  auto m = marker_head(x);
  if (config.marker_residual) m = m + t.x_in;
  return {m, j};
}

// ---- coupled ----

CoupledNetImpl::CoupledNetImpl(const SolverConfig& c) : config(c) {
  c.validate();
  const int W = c.width, J = c.num_joints();
  register_marker_tokens(*this, c, embed_in, embed_out, marker_id, occluded_token);
  joint_query = register_parameter("joint_query", torch::randn({J, W}) * 0.02);
  blocks = register_module("blocks", make_blocks(c, c.depth + c.rot_depth));
  norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({W})));
  marker_head = register_module("marker_head", nn::Linear(W, 3));
  joint_head = register_module("joint_head", nn::Linear(W, 3));
  rot_head = register_module("rot_head", nn::Linear(W, 6));
}

CoupledNetImpl::Output CoupledNetImpl::forward(const torch::Tensor& markers, const torch::Tensor& visible) {
  const auto B = markers.size(0), K = markers.size(1);
  const auto J = joint_query.size(0), W = joint_query.size(1);
  const MarkerTokens t = marker_tokens(embed_in, embed_out, occluded_token, marker_id, markers, visible);
  auto x = norm(run_blocks(blocks, torch::cat({t.tokens, joint_query.unsqueeze(0).expand({B, J, W})}, 1)));
  auto m = marker_head(x.slice(1, 0, K));
  if (config.marker_residual) m = m + t.x_in;
  auto jt = x.slice(1, K, K + J);
  return {m, joint_head(jt), rot_head(jt)};
}

// ---- ArchNets ----

std::vector<std::pair<std::string, torch::nn::Module*>> ArchNets::modules() const {
  std::vector<std::pair<std::string, torch::nn::Module*>> m;
  if (denoiser) m.emplace_back("denoiser.", denoiser.ptr().get());
  if (no_chain) m.emplace_back("no_chain.", no_chain.ptr().get());
  if (rotation) m.emplace_back("rotation.", rotation.ptr().get());
  if (coupled) m.emplace_back("coupled.", coupled.ptr().get());
  return m;
}

std::vector<torch::Tensor> ArchNets::parameters() const {
  std::vector<torch::Tensor> p;
  for (auto& [name, m] : modules()) {
    auto q = m->parameters();
    p.insert(p.end(), q.begin(), q.end());
  }
  return p;
}

void ArchNets::train(bool on) {
  for (auto& [name, m] : modules()) m->train(on);
}

ArchNets::Output ArchNets::forward(const torch::Tensor& centred, const torch::Tensor& visible) {
  Output o;
  if (arch == "denoiser" || arch == "neighbour-fill") {
    auto d = denoiser->forward(centred, visible);
    o.markers = d.markers;
    o.joints = d.joints;
    o.rotations = rotation_from_6d(d.six);
  } else if (arch == "coupled") {
    auto d = coupled->forward(centred, visible);
    o.markers = d.markers;
    o.joints = d.joints;
    o.rotations = rotation_from_6d(d.six);
  } else {
    auto p = no_chain->forward(centred, visible);
    o.markers = p.markers;
    o.joints = p.joints;
    auto pm = p.markers.detach(), pj = p.joints.detach();
    auto al = align_batch(pm, config);
    auto six = rotation->forward(apply_alignment(al, pm), apply_alignment(al, pj));
    o.rotations = torch::matmul(al.R.transpose(-2, -1).unsqueeze(1), rotation_from_6d(six));
  }
  return o;
}

ArchNets make_arch_nets(const std::string& arch, const SolverConfig& config, const ArchOptions& options) {
  check_arch(arch, "baseline nets");
  if (arch == "openmocap") throw Error("baseline nets: 'openmocap' is the solver itself (train::make_nets)");
  ArchNets n;
  n.arch = arch;
  n.config = config;
  n.options = options;
  if (arch == "denoiser" || arch == "neighbour-fill") {
    n.denoiser = DenoiserNet(config, options);
  } else if (arch == "no-chain") {
    n.no_chain = NoChainNet(config, options);
    n.rotation = RotationNet(config);
  } else {
    n.coupled = CoupledNet(config);
  }
  return n;
}

ArchLoss arch_loss(const ArchNets::Output& p, const torch::Tensor& gm, const torch::Tensor& gj,
                   const torch::Tensor& gr, const torch::Tensor& w_occ, const torch::Tensor& w_shift,
                   const torch::Tensor& w_clean, double w_vis, double w_rot) {
  auto dm = (p.markers - gm).norm(2, -1) * 100.0;  // cm
  auto mean_w = [&](const torch::Tensor& w) { return (dm * w).sum() / w.sum().clamp_min(1.0); };
  auto l_occ = mean_w(w_occ), l_sh = mean_w(w_shift), l_cl = mean_w(w_clean);
  auto l_j = (p.joints - gj).norm(2, -1).mean() * 100.0;
  auto l_r = geodesic_angle(p.rotations, gr).mean() * (180.0 / M_PI);
  ArchLoss l;
  l.total = l_occ + l_sh + 2.0 * l_j + w_vis * l_cl + w_rot * l_r;
  l.m_occ = l_occ.item<double>();
  l.m_shift = l_sh.item<double>();
  l.m_clean = l_cl.item<double>();
  l.joints = l_j.item<double>();
  l.rot_deg = l_r.item<double>();
  return l;
}

SolveOutput solve(ArchNets& nets, const torch::Tensor& markers, const torch::Tensor& visible) {
  SolveOutput o;
  auto cb = centre_batch(markers, visible);
  o.valid = cb.usable.any(1);
  auto f = nets.forward(cb.markers, cb.usable);
  auto c = cb.centres.unsqueeze(1);
  o.markers = f.markers + c;
  o.joints = f.joints + c;
  o.rotations = f.rotations;
  return o;
}

void solve_frames(ArchNets& nets, const Vec3f* markers, const std::uint8_t* visible, int n,
                  std::vector<SolverModel::Output>& out) {
  const int K = nets.config.num_markers(), J = nets.config.num_joints();
  out.assign(static_cast<size_t>(n), SolverModel::Output{});
  if (n <= 0) return;
  torch::NoGradGuard ng;
  std::vector<float> m(static_cast<size_t>(n) * K * 3);
  std::vector<std::uint8_t> v(static_cast<size_t>(n) * K);
  for (size_t i = 0; i < v.size(); ++i) {
    const bool ok = visible[i] && markers[i].allFinite();
    v[i] = ok ? 1 : 0;
    for (int a = 0; a < 3; ++a) m[i * 3 + a] = ok ? markers[i][a] : 0.f;
  }
  auto tm = torch::from_blob(m.data(), {n, K, 3}, torch::kFloat);
  auto tv = torch::from_blob(v.data(), {n, K}, torch::kUInt8);
  auto s = solve(nets, tm, tv);
  auto pm = s.markers.contiguous(), pj = s.joints.contiguous(), pr = s.rotations.contiguous();
  auto valid = s.valid.contiguous();
  const float* mp = pm.data_ptr<float>();
  const float* jp = pj.data_ptr<float>();
  const float* rp = pr.data_ptr<float>();
  const bool* vp = valid.data_ptr<bool>();
  for (int i = 0; i < n; ++i) {
    auto& o = out[i];
    o.valid = vp[i];
    o.num_visible = 0;
    for (int k = 0; k < K; ++k) o.num_visible += v[static_cast<size_t>(i) * K + k];
    o.joints.assign(J, Vec3::Zero());
    o.markers.assign(K, Vec3::Zero());
    o.joint_rotations.assign(J, Quat::Identity());
    if (!o.valid) continue;
    for (int k = 0; k < K; ++k) {
      const float* q = mp + (static_cast<size_t>(i) * K + k) * 3;
      o.markers[k] = Vec3(q[0], q[1], q[2]);
    }
    for (int j = 0; j < J; ++j) {
      const float* q = jp + (static_cast<size_t>(i) * J + j) * 3;
      o.joints[j] = Vec3(q[0], q[1], q[2]);
      const float* r = rp + (static_cast<size_t>(i) * J + j) * 9;
      Mat3 R;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) R(a, b) = r[a * 3 + b];
      o.joint_rotations[j] = Quat(R).normalized();
    }
  }
}

NpzArchive export_arch_weights(const ArchNets& nets) {
  NpzArchive a;
  for (auto& [prefix, m] : nets.modules()) add_module_weights(a, prefix, *m);
  return a;
}

void save_arch_model(const std::filesystem::path& dir, const ArchNets& nets, ModelCard card) {
  card.config = nets.config;
  if (!card.extra.is_object()) card.extra = Json::object();
  card.extra["arch"] = nets.arch;
  card.extra["arch_options"] = nets.options.to_json();
  write_model_files(dir, card, export_arch_weights(nets));
}

ArchNets load_arch_model(const std::filesystem::path& dir, ModelCard* card_out) {
  auto files = read_model_files(dir);
  const std::string card_file = model_card_path(dir).string(), npz = model_weights_path(dir).string();
  const std::string arch = card_arch(files.card, card_file);
  if (arch == "openmocap")
    throw Error::in_file(card_file, "this is an 'openmocap' solver model, not a baseline (use SolverModel)");
  ArchOptions opts;
  try {
    opts = ArchOptions::from_json(files.card.extra.value("arch_options", Json::object()));
  } catch (const Error& e) {
    throw Error::in_file(card_file, e.what());
  }
  auto nets = make_arch_nets(arch, files.card.config, opts);
  for (auto& [prefix, m] : nets.modules()) load_module_weights(files.weights, prefix, *m, npz);
  nets.train(false);
  if (card_out) *card_out = files.card;
  return nets;
}

}  // namespace omc::train
