// Eigen inference of the two solver networks (float, row-major buffers in a
// per-thread workspace). The maths mirrors src/train/nets.cpp exactly:
// pre-norm blocks x += proj(attn(LN1 x)); x += fc2(gelu_tanh(fc1(LN2 x))),
// one qkv Linear split [q | k | v], heads contiguous inside each part.
#include "openmocap/solver/solver_model.hpp"

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rotation.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/solver/alignment.hpp"

namespace omc {

using solver_detail::Block;
using solver_detail::LayerNorm;
using solver_detail::Linear;
using solver_detail::RowMatF;
using solver_detail::RowVecF;

namespace {

constexpr float kLnEps = 1e-5f;

const NpyArray& find_param(const NpzArchive& w, const std::string& name,
                           const std::vector<std::size_t>& shape) {
  auto it = w.find(name);
  if (it == w.end()) throw Error("solver weights: missing parameter '" + name + "'");
  if (it->second.shape != shape) {
    auto str = [](const std::vector<std::size_t>& s) {
      std::string r = "(";
      for (size_t i = 0; i < s.size(); ++i) r += (i ? "," : "") + std::to_string(s[i]);
      return r + ")";
    };
    throw Error("solver weights: parameter '" + name + "' has shape " + str(it->second.shape) +
                ", expected " + str(shape));
  }
  return it->second;
}

RowMatF load_mat(const NpzArchive& w, const std::string& name, int rows, int cols) {
  auto v = find_param(w, name, {static_cast<size_t>(rows), static_cast<size_t>(cols)}).to_floats();
  return Eigen::Map<RowMatF>(v.data(), rows, cols);
}
RowVecF load_vec(const NpzArchive& w, const std::string& name, int n) {
  auto v = find_param(w, name, {static_cast<size_t>(n)}).to_floats();
  return Eigen::Map<RowVecF>(v.data(), n);
}
Linear load_linear(const NpzArchive& w, const std::string& p, int in, int out) {
  return {load_mat(w, p + ".weight", out, in), load_vec(w, p + ".bias", out)};
}
LayerNorm load_norm(const NpzArchive& w, const std::string& p, int n) {
  return {load_vec(w, p + ".weight", n), load_vec(w, p + ".bias", n)};
}
std::vector<Block> load_blocks(const NpzArchive& w, const std::string& p, int depth, int W, int Hd) {
  std::vector<Block> blocks;
  for (int i = 0; i < depth; ++i) {
    std::string b = p + ".blocks." + std::to_string(i);
    blocks.push_back({load_norm(w, b + ".norm1", W), load_linear(w, b + ".qkv", W, 3 * W),
                      load_linear(w, b + ".proj", W, W), load_norm(w, b + ".norm2", W),
                      load_linear(w, b + ".fc1", W, Hd), load_linear(w, b + ".fc2", Hd, W)});
  }
  return blocks;
}

template <class In>
void linear(const In& X, const Linear& L, RowMatF& Y) {
  // The bias first (row copies: replicate() of a row vector is not
  // vectorised), then the product added to it; `=` would zero the
  // destination and then need a second pass for the bias.
  Y.resize(X.rows(), L.W.rows());
  for (Eigen::Index r = 0; r < Y.rows(); ++r) Y.row(r) = L.b;
  Y.noalias() += X * L.W.transpose();
}

void layer_norm(const RowMatF& X, const LayerNorm& p, RowMatF& Y) {
  Y.resize(X.rows(), X.cols());
  const float inv_n = 1.0f / static_cast<float>(X.cols());
  for (Eigen::Index r = 0; r < X.rows(); ++r) {
    const float mean = X.row(r).sum() * inv_n;
    auto xc = X.row(r).array() - mean;
    const float var = xc.square().sum() * inv_n;
    const float inv = 1.0f / std::sqrt(var + kLnEps);
    Y.row(r).array() = (xc * inv) * p.g.array() + p.b.array();
  }
}

/// Rows q0..T-1 of each of the n frames of X ([n*T, W]) into Y ([n*(T-q0), W]).
void gather_tokens(const RowMatF& X, int n, int T, int q0, RowMatF& Y) {
  const Eigen::Index Tq = T - q0;
  Y.resize(n * Tq, X.cols());
  for (int f = 0; f < n; ++f) Y.middleRows(f * Tq, Tq) = X.middleRows(static_cast<Eigen::Index>(f) * T + q0, Tq);
}

void gelu_tanh(RowMatF& M) {
  auto a = M.array();
  a = 0.5f * a * (1.0f + (0.7978845608028654f * (a + 0.044715f * a.cube())).tanh());
}

}  // namespace

SolverModel SolverModel::load(const std::filesystem::path& dir) {
  auto files = read_model_files(dir);
  // Baseline and ablation models (openmocap train --arch ...) share the card
  // format but not the weights: say so instead of "missing parameter".
  const Json& extra = files.card.extra;
  if (extra.is_object() && extra.contains("arch") && extra["arch"].is_string() &&
      extra["arch"].get<std::string>() != "openmocap")
    throw Error::in_file(model_card_path(dir).string(),
                         "this is a '" + extra["arch"].get<std::string>() +
                             "' model (a baseline/ablation): only `openmocap eval` runs it; solve, serve and "
                             "demo need an 'openmocap' model");
  try {
    return from_weights(files.card, files.weights);
  } catch (const Error& e) {
    throw Error::in_file(model_weights_path(dir).string(), e.message());
  }
}

namespace {

/// Left/right maps of the model's markers (its layout's `mirror` entries) and
/// joints (mirror_joint_name); both empty unless every marker and joint has a
/// counterpart, the maps are involutions, and the layout is a known one.
void left_right_maps(const SolverConfig& c, std::vector<int>& markers, std::vector<int>& joints) {
  markers.clear();
  joints.clear();
  const int K = c.num_markers(), J = c.num_joints();
  std::vector<int> mk(static_cast<size_t>(K)), mj(static_cast<size_t>(J));
  try {
    const MarkerLayout layout = MarkerLayout::builtin(c.layout);
    if (layout.names() != c.marker_names) return;
    for (int k = 0; k < K; ++k) mk[k] = layout.mirror_index(k);
  } catch (const Error&) {
    return;  // a layout we do not ship (tests, custom files): no mirror map
  }
  for (int j = 0; j < J; ++j) {
    auto it = std::find(c.joint_names.begin(), c.joint_names.end(), mirror_joint_name(c.joint_names[j]));
    if (it == c.joint_names.end()) return;
    mj[j] = static_cast<int>(it - c.joint_names.begin());
  }
  for (int k = 0; k < K; ++k)
    if (mk[k] < 0 || mk[k] >= K || mk[mk[k]] != k) return;
  for (int j = 0; j < J; ++j)
    if (mj[mj[j]] != j) return;
  markers = std::move(mk);
  joints = std::move(mj);
}

Vec3 mirror_point_x(const Vec3& p) { return Vec3(-p.x(), p.y(), p.z()); }

}  // namespace

Quat mirror_rotation_x(const Quat& q) { return Quat(q.w(), q.x(), -q.y(), -q.z()); }

namespace {
/// The aligned point T p as the rotation net reads it (3 floats at d).
void store_aligned(const RigidTransform& T, const Vec3& p, float* d) {
  const Vec3 a = T * p;
  for (int x = 0; x < 3; ++x) d[x] = static_cast<float>(a[x]);
}
/// A joint's world rotation from the rotation net's raw 6D output (6 floats)
/// in the aligned frame; Rt undoes the alignment.
Quat world_rotation(const Mat3& Rt, const float* six_out) {
  Rot6 six;
  for (int x = 0; x < 6; ++x) six[x] = six_out[x];
  return Quat(Rt * rotation_from_6d(six)).normalized();
}
}  // namespace

MirrorRotation parse_mirror_rotation(const std::string& value) {
  if (value == "card") return MirrorRotation::card;
  if (value == "on") return MirrorRotation::on;
  if (value == "off") return MirrorRotation::off;
  throw Error("mirror rotation '" + value + "': expected card, on or off");
}

SolverModel SolverModel::from_weights(const ModelCard& card, const NpzArchive& w) {
  card.config.validate();
  SolverModel m;
  m.card_ = card;
  const auto& c = card.config;
  m.reference_ = c.reference_markers();
  left_right_maps(c, m.mirror_marker_, m.mirror_joint_);
  if (card.mirror_rotation && !m.can_mirror())
    throw Error("model card: \"mirror_rotation\" is true, but layout '" + c.layout +
                "' and the skeleton have no complete left/right map to mirror with");
  if (!card.segment_refine.empty()) {
    try {
      m.refiner_ = SegmentRefiner(c, card_rest_joints(card), card.segment_refine);
    } catch (const Error& e) {
      throw Error(std::string("model card: ") + e.what());
    }
  }
  const int W = c.width, K = c.num_markers(), J = c.num_joints(), Hd = c.mlp_ratio * c.width;
  auto& p = m.pos_;
  p.embed_in = load_linear(w, "position.embed_in", 3, W);
  p.embed_out = load_linear(w, "position.embed_out", W, W);
  p.marker_id = load_mat(w, "position.marker_id", K, W);
  p.occluded_token = load_vec(w, "position.occluded_token", W);
  p.joint_query = load_mat(w, "position.joint_query", J, W);
  p.blocks = load_blocks(w, "position", c.depth, W, Hd);
  p.norm = load_norm(w, "position.norm", W);
  p.marker_head = load_linear(w, "position.marker_head", W, 3);
  p.joint_head = load_linear(w, "position.joint_head", W, 3);
  auto& r = m.rot_;
  m.rot_features_ = rotation_feature_layout(c);
  r.marker_embed_in = load_linear(w, "rotation.marker_embed_in", m.rot_features_.marker_dim, W);
  r.marker_embed_out = load_linear(w, "rotation.marker_embed_out", W, W);
  r.marker_id = load_mat(w, "rotation.marker_id", K, W);
  if (c.use_joint_tokens) {
    r.joint_embed_in = load_linear(w, "rotation.joint_embed_in", m.rot_features_.joint_dim, W);
    r.joint_embed_out = load_linear(w, "rotation.joint_embed_out", W, W);
  }
  r.joint_query = load_mat(w, "rotation.joint_query", J, W);
  r.blocks = load_blocks(w, "rotation", c.rot_depth, W, Hd);
  r.norm = load_norm(w, "rotation.norm", W);
  r.head = load_linear(w, "rotation.head", W, 6);
  // The attention's 1/sqrt(d) goes into the query weights once, not into
  // every score of every call.
  const float scale = 1.0f / std::sqrt(static_cast<float>(W / c.heads));
  for (auto* blocks : {&p.blocks, &r.blocks})
    for (Block& b : *blocks) {
      b.qkv.W.topRows(W) *= scale;
      b.qkv.b.head(W) *= scale;
    }
  return m;
}

const RowMatF& SolverModel::encode(int n, int T, const std::vector<Block>& blocks, const LayerNorm& norm,
                                  Workspace& ws, int keep_from) const {
  const int W = card_.config.width, heads = card_.config.heads, d = W / heads;
  // With keep_from > 0 the last block works on buffers of its own (always
  // n * (T - keep_from) rows), so that no buffer changes size between calls.
  const bool keep_some = keep_from > 0;
  if (blocks.empty() && keep_some) {
    gather_tokens(ws.X, n, T, keep_from, ws.XQ);
    layer_norm(ws.XQ, norm, ws.HQ);
    return ws.HQ;
  }
  for (size_t bi = 0; bi < blocks.size(); ++bi) {
    const Block& b = blocks[bi];
    // Tokens that query in this block: all of them, or in the last block
    // only those that come out (rows q0..T-1 of each frame).
    const bool compact = keep_some && bi + 1 == blocks.size();
    const int q0 = compact ? keep_from : 0, Tq = T - q0;
    RowMatF& X = compact ? ws.XQ : ws.X;
    RowMatF& A = compact ? ws.AQ : ws.A;
    RowMatF& S = compact ? ws.SQ : ws.S;
    RowMatF& H = compact ? ws.HQ : ws.H;
    RowMatF& M = compact ? ws.MQ : ws.M;
    layer_norm(ws.X, b.norm1, ws.H);  // every token gives keys and values
    linear(ws.H, b.qkv, ws.QKV);
    A.resize(static_cast<Eigen::Index>(n) * Tq, W);
    S.resize(Tq, T);
    for (int f = 0; f < n; ++f) {
      const Eigen::Index r0 = static_cast<Eigen::Index>(f) * T;
      for (int h = 0; h < heads; ++h) {
        auto Q = ws.QKV.block(r0 + q0, h * d, Tq, d);
        auto Kb = ws.QKV.block(r0, W + h * d, T, d);
        auto V = ws.QKV.block(r0, 2 * W + h * d, T, d);
        S.noalias() = Q * Kb.transpose();
        // Row by row over the row-major scores: contiguous rows keep Eigen's
        // packet exp (a broadcast expression over the whole matrix falls back
        // to scalar expf, a fifth of the solve on AVX2).
        for (int t = 0; t < Tq; ++t) {
          auto row = S.row(t).array();
          const float mx = row.maxCoeff();
          row = (row - mx).exp();  // the queries carry the 1/sqrt(d) (from_weights)
          row *= 1.0f / row.sum();
        }
        A.block(static_cast<Eigen::Index>(f) * Tq, h * d, Tq, d).noalias() = S * V;
      }
    }
    if (compact) gather_tokens(ws.X, n, T, q0, ws.XQ);
    linear(A, b.proj, H);
    X += H;
    layer_norm(X, b.norm2, H);
    linear(H, b.fc1, M);
    gelu_tanh(M);
    linear(M, b.fc2, H);
    X += H;
  }
  RowMatF& out = keep_some ? ws.HQ : ws.H;
  layer_norm(keep_some ? ws.XQ : ws.X, norm, out);
  return out;
}

void SolverModel::position_forward(const float* centred, const std::uint8_t* visible, int n,
                                   float* markers_out, float* joints_out, Workspace& ws) const {
  const auto& c = card_.config;
  const int W = c.width, K = c.num_markers(), J = c.num_joints(), T = K + J;
  const auto& p = pos_;
  ws.P = Eigen::Map<const RowMatF>(centred, static_cast<Eigen::Index>(n) * K, 3);
  linear(ws.P, p.embed_in, ws.M);
  gelu_tanh(ws.M);
  linear(ws.M, p.embed_out, ws.E);
  ws.X.resize(static_cast<Eigen::Index>(n) * T, W);
  for (int f = 0; f < n; ++f) {
    const Eigen::Index r0 = static_cast<Eigen::Index>(f) * T;
    for (int k = 0; k < K; ++k) {
      if (visible[f * K + k])
        ws.X.row(r0 + k) = ws.E.row(static_cast<Eigen::Index>(f) * K + k) + p.marker_id.row(k);
      else
        ws.X.row(r0 + k) = p.occluded_token + p.marker_id.row(k);
    }
    ws.X.block(r0 + K, 0, J, W) = p.joint_query;
  }
  const RowMatF& H = encode(n, T, p.blocks, p.norm, ws);
  for (int f = 0; f < n; ++f) {
    const Eigen::Index r0 = static_cast<Eigen::Index>(f) * T;
    Eigen::Map<RowMatF> mo(markers_out + static_cast<size_t>(f) * K * 3, K, 3);
    mo.noalias() = H.block(r0, 0, K, W) * p.marker_head.W.transpose();
    mo.rowwise() += p.marker_head.b;
    if (c.marker_residual)
      for (int k = 0; k < K; ++k)
        if (visible[f * K + k])
          mo.row(k) += Eigen::Map<const RowVecF>(centred + (static_cast<size_t>(f) * K + k) * 3, 3);
    Eigen::Map<RowMatF> jo(joints_out + static_cast<size_t>(f) * J * 3, J, 3);
    jo.noalias() = H.block(r0 + K, 0, J, W) * p.joint_head.W.transpose();
    jo.rowwise() += p.joint_head.b;
  }
}

void SolverModel::rotation_forward(const float* aligned_markers, const float* aligned_joints, int n,
                                   float* six_out, Workspace& ws) const {
  const auto& c = card_.config;
  const int W = c.width, K = c.num_markers(), J = c.num_joints(), T = K + J;
  const auto& r = rot_;
  ws.X.resize(static_cast<Eigen::Index>(n) * T, W);
  const RotationFeatureLayout& fl = rot_features_;
  const float* marker_in = aligned_markers;
  const float* joint_in = aligned_joints;
  if (fl.relative) {
    ws.rot_marker_in.resize(static_cast<size_t>(n) * K * fl.marker_dim);
    ws.rot_joint_in.resize(static_cast<size_t>(n) * J * fl.joint_dim);
    for (int f = 0; f < n; ++f)
      rotation_features(fl, aligned_markers + static_cast<size_t>(f) * K * 3,
                        aligned_joints + static_cast<size_t>(f) * J * 3,
                        ws.rot_marker_in.data() + static_cast<size_t>(f) * K * fl.marker_dim,
                        ws.rot_joint_in.data() + static_cast<size_t>(f) * J * fl.joint_dim);
    marker_in = ws.rot_marker_in.data();
    joint_in = ws.rot_joint_in.data();
  }
  ws.P = Eigen::Map<const RowMatF>(marker_in, static_cast<Eigen::Index>(n) * K, fl.marker_dim);
  linear(ws.P, r.marker_embed_in, ws.M);
  gelu_tanh(ws.M);
  linear(ws.M, r.marker_embed_out, ws.E);
  for (int f = 0; f < n; ++f)
    ws.X.block(static_cast<Eigen::Index>(f) * T, 0, K, W) =
        ws.E.block(static_cast<Eigen::Index>(f) * K, 0, K, W) + r.marker_id;
  if (c.use_joint_tokens) {
    ws.P = Eigen::Map<const RowMatF>(joint_in, static_cast<Eigen::Index>(n) * J, fl.joint_dim);
    linear(ws.P, r.joint_embed_in, ws.M);
    gelu_tanh(ws.M);
    linear(ws.M, r.joint_embed_out, ws.E);
    for (int f = 0; f < n; ++f)
      ws.X.block(static_cast<Eigen::Index>(f) * T + K, 0, J, W) =
          ws.E.block(static_cast<Eigen::Index>(f) * J, 0, J, W) + r.joint_query;
  } else {
    for (int f = 0; f < n; ++f) ws.X.block(static_cast<Eigen::Index>(f) * T + K, 0, J, W) = r.joint_query;
  }
  // Only the joint tokens feed the head.
  const RowMatF& H = encode(n, T, r.blocks, r.norm, ws, K);
  Eigen::Map<RowMatF> so(six_out, static_cast<Eigen::Index>(n) * J, 6);
  so.noalias() = H * r.head.W.transpose();
  so.rowwise() += r.head.b;
}

void SolverModel::solve(const Vec3f* markers, const std::uint8_t* visible, Output& out,
                        Workspace& ws, const SolveOptions& options) const {
  solve_impl(markers, visible, 1, &out, ws, options);
}

void SolverModel::solve_batch(const Vec3f* markers, const std::uint8_t* visible, int frames,
                              std::vector<Output>& out, Workspace& ws,
                              const SolveOptions& options) const {
  out.resize(static_cast<size_t>(frames));
  // Chunks keep the activations (chunk * (K + J) tokens) inside the caches;
  // the products are already compute-bound at this size.
  constexpr int kChunk = 16;
  const size_t K = static_cast<size_t>(num_markers());
  for (int f0 = 0; f0 < frames; f0 += kChunk)
    solve_impl(markers + f0 * K, visible + f0 * K, std::min(kChunk, frames - f0), out.data() + f0, ws,
               options);
}

void SolverModel::solve_impl(const Vec3f* markers, const std::uint8_t* visible, int frames,
                             Output* out, Workspace& ws, const SolveOptions& options) const {
  if (!options.mirror_average)
    solve_frames(markers, visible, frames, out, ws, options);
  else
    solve_mirror_averaged(markers, visible, frames, out, ws, options);
  if (!options.segment_refine || refiner_.empty()) return;
  for (int f = 0; f < frames; ++f)
    if (out[f].valid) refiner_.refine(out[f].joints, out[f].markers, out[f].joint_rotations);
}

void SolverModel::solve_mirror_averaged(const Vec3f* markers, const std::uint8_t* visible, int frames,
                                        Output* out, Workspace& ws, const SolveOptions& options) const {
  if (!can_mirror())
    throw Error("mirror averaging (--mirror-average) needs a model whose layout and skeleton have a complete "
                "left/right map; layout '" + card_.config.layout + "' of this model has none");
  const int K = num_markers(), J = num_joints();
  const size_t nK = static_cast<size_t>(frames) * K;
  ws.mirror_markers.resize(nK);
  ws.mirror_visible.resize(nK);
  for (int f = 0; f < frames; ++f)
    for (int k = 0; k < K; ++k) {
      const size_t src = static_cast<size_t>(f) * K + mirror_marker_[k], dst = static_cast<size_t>(f) * K + k;
      ws.mirror_markers[dst] = Vec3f(-markers[src].x(), markers[src].y(), markers[src].z());
      ws.mirror_visible[dst] = visible[src];
    }
  solve_frames(markers, visible, frames, out, ws, options);
  ws.mirror_out.resize(static_cast<size_t>(frames));
  solve_frames(ws.mirror_markers.data(), ws.mirror_visible.data(), frames, ws.mirror_out.data(), ws, options);
  for (int f = 0; f < frames; ++f) {
    Output& o = out[f];
    const Output& m = ws.mirror_out[f];
    if (!o.valid || !m.valid) continue;  // the same usable markers: both or neither
    for (int j = 0; j < J; ++j) {
      o.joints[j] = 0.5 * (o.joints[j] + mirror_point_x(m.joints[mirror_joint_[j]]));
      Quat b = mirror_rotation_x(m.joint_rotations[mirror_joint_[j]]);
      if (o.joint_rotations[j].dot(b) < 0) b.coeffs() = -b.coeffs();
      o.joint_rotations[j].coeffs() += b.coeffs();
      o.joint_rotations[j].normalize();
    }
    for (int k = 0; k < K; ++k) o.markers[k] = 0.5 * (o.markers[k] + mirror_point_x(m.markers[mirror_marker_[k]]));
  }
}

void SolverModel::solve_frames(const Vec3f* markers, const std::uint8_t* visible, int frames,
                               Output* out, Workspace& ws, const SolveOptions& options) const {
  const auto& c = card_.config;
  const int K = c.num_markers(), J = c.num_joints();
  const size_t nK = static_cast<size_t>(frames) * K, nJ = static_cast<size_t>(frames) * J;
  ws.scratch.resize(static_cast<size_t>(K));
  ws.vis.resize(nK);
  ws.centred.resize(nK * 3);
  ws.centres.resize(static_cast<size_t>(frames));
  ws.frame_index.resize(static_cast<size_t>(frames));
  // 1. Usable markers, robust centre, compaction of the solvable frames.
  int n = 0;
  for (int f = 0; f < frames; ++f) {
    Output& o = out[f];
    o.joints.resize(static_cast<size_t>(J));
    o.joint_rotations.resize(static_cast<size_t>(J));
    o.markers.resize(static_cast<size_t>(K));
    const Vec3f* m = markers + static_cast<size_t>(f) * K;
    const std::uint8_t* v = visible + static_cast<size_t>(f) * K;
    Vec3 centre;
    o.num_visible = robust_centre(m, v, K, centre, ws.scratch.data());
    o.centre = centre;
    o.valid = o.num_visible >= std::max(1, options.min_visible);
    if (!o.valid) {
      for (auto& p : o.joints) p.setZero();
      for (auto& p : o.markers) p.setZero();
      for (auto& q : o.joint_rotations) q.setIdentity();
      o.alignment = RigidTransform{};
      continue;
    }
    ws.frame_index[n] = f;
    ws.centres[n] = centre;
    for (int k = 0; k < K; ++k) {
      const bool use = marker_usable(m[k], v[k]);
      ws.vis[static_cast<size_t>(n) * K + k] = use ? 1 : 0;
      float* dst = &ws.centred[(static_cast<size_t>(n) * K + k) * 3];
      for (int a = 0; a < 3; ++a) dst[a] = use ? static_cast<float>(m[k][a] - centre[a]) : 0.0f;
    }
    ++n;
  }
  if (n == 0) return;
  (void)nJ;
  // 2. Position net.
  ws.pos_markers.resize(static_cast<size_t>(n) * K * 3);
  ws.pos_joints.resize(static_cast<size_t>(n) * J * 3);
  position_forward(ws.centred.data(), ws.vis.data(), n, ws.pos_markers.data(), ws.pos_joints.data(), ws);
  // 3. Alignment of the predicted reference markers onto the T-pose ones.
  ws.pred_world.resize(static_cast<size_t>(K));
  ws.align.resize(static_cast<size_t>(n));
  ws.al_markers.resize(static_cast<size_t>(n) * K * 3);
  ws.al_joints.resize(static_cast<size_t>(n) * J * 3);
  for (int i = 0; i < n; ++i) {
    Output& o = out[ws.frame_index[i]];
    const Vec3& centre = ws.centres[i];
    for (int k = 0; k < K; ++k) {
      const float* s = &ws.pos_markers[(static_cast<size_t>(i) * K + k) * 3];
      ws.pred_world[k] = Vec3(s[0], s[1], s[2]) + centre;
      // SolverConfig::keep_visible_m: a visible marker that the net barely
      // moves is taken as unshifted and kept exactly as observed.
      if (c.keep_visible_m > 0) {
        const size_t q = static_cast<size_t>(ws.frame_index[i]) * K + k;
        const Vec3f& in = markers[q];
        if (marker_usable(in, visible[q]) && (in.cast<double>() - ws.pred_world[k]).norm() < c.keep_visible_m)
          ws.pred_world[k] = in.cast<double>();
      }
      o.markers[k] = ws.pred_world[k];
    }
    for (int j = 0; j < J; ++j) {
      const float* s = &ws.pos_joints[(static_cast<size_t>(i) * J + j) * 3];
      o.joints[j] = Vec3(s[0], s[1], s[2]) + centre;
    }
    const RigidTransform T = align_to_reference(ws.pred_world, c.reference_indices, reference_);
    ws.align[i] = T;
    o.alignment = T;
    for (int k = 0; k < K; ++k) store_aligned(T, o.markers[k], &ws.al_markers[(static_cast<size_t>(i) * K + k) * 3]);
    for (int j = 0; j < J; ++j) store_aligned(T, o.joints[j], &ws.al_joints[(static_cast<size_t>(i) * J + j) * 3]);
  }
  // 4. Rotation net; world rotations undo the alignment.
  ws.six.resize(static_cast<size_t>(n) * J * 6);
  rotation_forward(ws.al_markers.data(), ws.al_joints.data(), n, ws.six.data(), ws);
  for (int i = 0; i < n; ++i) {
    Output& o = out[ws.frame_index[i]];
    const Mat3 Rt = ws.align[i].R.transpose();
    for (int j = 0; j < J; ++j) o.joint_rotations[j] = world_rotation(Rt, &ws.six[(static_cast<size_t>(i) * J + j) * 6]);
  }
  if (mirrors_rotation(options)) mirror_average_rotations(n, out, ws);
}

void SolverModel::mirror_average_rotations(int n, Output* out, Workspace& ws) const {
  if (!can_mirror())
    throw Error("rotation mirror averaging (--mirror-rotation) needs a model whose layout and skeleton have a "
                "complete left/right map; layout '" + card_.config.layout + "' of this model has none");
  const auto& c = card_.config;
  const int K = c.num_markers(), J = c.num_joints();
  // The mirror image of each solved frame, aligned as the plain pass aligns.
  for (int i = 0; i < n; ++i) {
    const Output& o = out[ws.frame_index[i]];
    for (int k = 0; k < K; ++k) ws.pred_world[k] = mirror_point_x(o.markers[mirror_marker_[k]]);
    const RigidTransform T = align_to_reference(ws.pred_world, c.reference_indices, reference_);
    ws.align[i] = T;
    for (int k = 0; k < K; ++k)
      store_aligned(T, ws.pred_world[k], &ws.al_markers[(static_cast<size_t>(i) * K + k) * 3]);
    for (int j = 0; j < J; ++j)
      store_aligned(T, mirror_point_x(o.joints[mirror_joint_[j]]), &ws.al_joints[(static_cast<size_t>(i) * J + j) * 3]);
  }
  rotation_forward(ws.al_markers.data(), ws.al_joints.data(), n, ws.six.data(), ws);
  for (int i = 0; i < n; ++i) {
    Output& o = out[ws.frame_index[i]];
    const Mat3 Rt = ws.align[i].R.transpose();
    for (int j = 0; j < J; ++j) {
      // Joint j of the mirror image is joint mirror_joint_[j] of the frame.
      Quat b = mirror_rotation_x(world_rotation(Rt, &ws.six[(static_cast<size_t>(i) * J + j) * 6]));
      Quat& a = o.joint_rotations[mirror_joint_[j]];
      if (a.dot(b) < 0) b.coeffs() = -b.coeffs();
      a.coeffs() += b.coeffs();
      a.normalize();
    }
  }
}

void SolverModel::local_rotations(const Output& out, std::vector<Quat>& local) const {
  const auto& parents = card_.config.parents;
  local.resize(parents.size());
  for (size_t j = 0; j < parents.size(); ++j) {
    const int p = parents[j];
    local[j] = p < 0 ? out.joint_rotations[j]
                     : (out.joint_rotations[p].conjugate() * out.joint_rotations[j]).normalized();
  }
}

}  // namespace omc
