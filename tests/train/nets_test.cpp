// libtorch networks vs the Eigen path, losses, overfitting, model files.
// One translation unit (torch headers compile slowly).
#include <gtest/gtest.h>

#include <algorithm>

#include <chrono>
#include <cmath>
#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rotation.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/train/nets.hpp"
#include "test_data.hpp"
#include "train_fixtures.hpp"

namespace omc {
namespace {

using train::SolverNets;

SolverConfig small_config(int K, int J, int width, int depth, int rot_depth, bool joint_tokens = true) {
  return test::synthetic_config(K, J, width, depth, rot_depth, 4, joint_tokens);
}

// Moves every parameter off its default (LayerNorm 1/0 included) so that a
// wrong mapping of any parameter shows in the parity test.
void perturb(SolverNets& nets, double s = 0.2) {
  torch::NoGradGuard ng;
  for (auto& p : nets.parameters()) p.add_(torch::randn_like(p) * s);
}

struct Batch {
  torch::Tensor markers, visible;  // [B,K,3] world, [B,K] bool
};
Batch random_batch(int B, int K, double p_occ, unsigned seed) {
  torch::manual_seed(seed);
  Batch b;
  b.markers = torch::randn({B, K, 3}) * 0.4 + torch::tensor({1.5f, -0.7f, 1.0f});
  b.visible = torch::rand({B, K}) >= p_occ;
  return b;
}

double max_abs(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

struct ParityResult {
  double markers = 0, joints = 0, rotations = 0;
  double kept = 0;  ///< fraction of the visible markers output exactly as observed (Eigen)
  double median_moved = 0;  ///< about the median distance of a visible marker's output from its input (Eigen)
};

ParityResult parity(const SolverConfig& cfg, int B, bool batched) {
  torch::manual_seed(3);
  auto nets = train::make_nets(cfg);
  perturb(nets);
  nets.train(false);
  ModelCard card;
  card.config = cfg;
  auto model = SolverModel::from_weights(card, train::export_weights(nets));
  ParityResult r;
  std::vector<double> moved;
  for (unsigned trial = 0; trial < 3; ++trial) {
    auto b = random_batch(B, cfg.num_markers(), 0.1 + 0.2 * trial, 100 + trial);
    torch::NoGradGuard ng;
    auto ref = train::solve(nets, b.markers, b.visible);
    auto m = b.markers.contiguous();
    auto v = b.visible.to(torch::kUInt8).contiguous();
    const auto* mp = reinterpret_cast<const Vec3f*>(m.data_ptr<float>());
    const auto* vp = v.data_ptr<std::uint8_t>();
    SolverModel::Workspace ws;
    std::vector<SolverModel::Output> out(B);
    if (batched) {
      model.solve_batch(mp, vp, B, out, ws);
    } else {
      for (int f = 0; f < B; ++f)
        model.solve(mp + f * cfg.num_markers(), vp + f * cfg.num_markers(), out[f], ws);
    }
    const int K = cfg.num_markers(), J = cfg.num_joints();
    auto em = torch::empty({B, K, 3}), ej = torch::empty({B, J, 3}), er = torch::empty({B, J, 3, 3});
    int visible = 0, kept = 0;
    for (int f = 0; f < B; ++f) {
      EXPECT_TRUE(out[f].valid);
      for (int k = 0; k < K; ++k)
        if (vp[f * K + k]) {
          ++visible;
          const double d = (out[f].markers[k] - mp[f * K + k].cast<double>()).norm();
          kept += d < 1e-7 ? 1 : 0;
          moved.push_back(d);
        }
      for (int k = 0; k < K; ++k)
        for (int a = 0; a < 3; ++a) em[f][k][a] = out[f].markers[k][a];
      for (int j = 0; j < J; ++j) {
        Mat3 R = out[f].joint_rotations[j].toRotationMatrix();
        for (int a = 0; a < 3; ++a) {
          ej[f][j][a] = out[f].joints[j][a];
          for (int c = 0; c < 3; ++c) er[f][j][a][c] = R(a, c);
        }
      }
    }
    r.markers = std::max(r.markers, max_abs(em, ref.markers));
    r.joints = std::max(r.joints, max_abs(ej, ref.joints));
    r.rotations = std::max(r.rotations, max_abs(er, ref.rotations));
    r.kept += static_cast<double>(kept) / visible / 3.0;
  }
  // Half-way between the two middle distances: no marker sits at the
  // threshold, where float rounding could keep it in one path only.
  std::sort(moved.begin(), moved.end());
  r.median_moved = 0.5 * (moved[moved.size() / 2] + moved[moved.size() / 2 + 1]);
  return r;
}

// Markers and joints to 1e-4 m, rotation matrices to `rotation_tolerance`.
void expect_parity(const ParityResult& r, const char* label, double rotation_tolerance = 1e-4) {
  std::printf("parity %s: markers %.2e joints %.2e rotations %.2e\n", label, r.markers, r.joints, r.rotations);
  EXPECT_LT(r.markers, 1e-4) << label;
  EXPECT_LT(r.joints, 1e-4) << label;
  EXPECT_LT(r.rotations, rotation_tolerance) << label;
}

TEST(Parity, EigenMatchesLibtorchSingleFrame) {
  expect_parity(parity(small_config(41, 31, 32, 2, 2), 6, false), "single");
}

TEST(Parity, EigenMatchesLibtorchBatchedWithoutJointTokens) {
  // 20 frames cross a 16-frame chunk.
  expect_parity(parity(small_config(41, 31, 64, 2, 1, false), 20, true), "batched (no joint tokens)");
}

TEST(Parity, EigenMatchesLibtorchBatchedWithJointTokens) {
  expect_parity(parity(small_config(20, 12, 32, 3, 2, true), 16, true), "batched");
}

// No blocks at all: the rotation net's joint tokens still come out alone
// (SolverModel::encode with keep_from and no last block to do it).
TEST(Parity, EigenMatchesLibtorchWithoutBlocks) {
  expect_parity(parity(small_config(20, 12, 32, 0, 0, true), 6, true), "no blocks");
}

SolverConfig relative_config(int K, int J, int width, int depth, int rot_depth, bool joint_markers = false) {
  SolverConfig c = small_config(K, J, width, depth, rot_depth, true);
  c.rotation_relative = true;
  c.rotation_joint_markers = joint_markers;
  for (int k = 0; k < K; ++k) c.marker_anchors.push_back((k * 7) % J);
  return c;
}

// The rotation net alone matches to ~1e-6 (RotationNet.RelativeInputsMatchTheEigenFeatures);
// in the whole solve the 1e-6 position differences reach the segment vectors,
// and the perturbed random weights give some near-parallel 6D pairs, whose
// Gram-Schmidt amplifies them (measured 1.7e-4): rotations to 5e-4.
TEST(Parity, EigenMatchesLibtorchWithRelativeRotationInputs) {
  expect_parity(parity(relative_config(41, 31, 32, 2, 2), 20, true), "relative", 5e-4);
}

TEST(Parity, EigenMatchesLibtorchWithJointMarkerInputs) {
  expect_parity(parity(relative_config(41, 31, 32, 2, 2, true), 20, true), "joint markers", 5e-4);
}

TEST(Parity, EigenMatchesLibtorchKeepingVisibleMarkers) {
  SolverConfig cfg = relative_config(41, 31, 32, 2, 2, true);
  const ParityResult off = parity(cfg, 20, true);
  EXPECT_EQ(off.kept, 0.0);  // off: the net moves every marker
  cfg.keep_visible_m = off.median_moved;  // about half of them are kept
  const ParityResult r = parity(cfg, 20, true);
  expect_parity(r, "keep visible", 5e-4);
  std::printf("kept %.3f of the visible markers\n", r.kept);
  EXPECT_GT(r.kept, 0.1);  // the rule takes effect on some markers, not on all
  EXPECT_LT(r.kept, 0.9);
}

TEST(RotationNet, RelativeInputsMatchTheEigenFeatures) {
  torch::manual_seed(4);
  const int B = 3;
  for (bool joint_markers : {false, true}) {
    const SolverConfig c = relative_config(20, 12, 32, 1, 1, joint_markers);
    train::RotationNet net(c);
    const int K = c.num_markers(), J = c.num_joints();
    auto m = torch::randn({B, K, 3}), p = torch::randn({B, J, 3});
    const auto in = net->rotation_input(m, p);
    const RotationFeatureLayout l = rotation_feature_layout(c);
    ASSERT_EQ(l.joint_dim, joint_markers ? 6 + 3 * l.max_children + 3 * l.max_joint_markers : 6 + 3 * l.max_children);
    ASSERT_EQ(in.markers.sizes(), (std::vector<int64_t>{B, K, l.marker_dim}));
    ASSERT_EQ(in.joints.sizes(), (std::vector<int64_t>{B, J, l.joint_dim}));
    std::vector<float> mf(static_cast<size_t>(K) * l.marker_dim), jf(static_cast<size_t>(J) * l.joint_dim);
    for (int b = 0; b < B; ++b) {
      auto mb = m[b].contiguous(), pb = p[b].contiguous();
      rotation_features(l, mb.data_ptr<float>(), pb.data_ptr<float>(), mf.data(), jf.data());
      EXPECT_LT(max_abs(in.markers[b], torch::from_blob(mf.data(), {K, l.marker_dim})), 1e-6) << joint_markers;
      EXPECT_LT(max_abs(in.joints[b], torch::from_blob(jf.data(), {J, l.joint_dim})), 1e-6) << joint_markers;
    }
  }
  // The Eigen net on the same aligned inputs gives the same raw 6D outputs.
  for (bool joint_markers : {false, true}) {
    torch::manual_seed(5);
    auto nets = train::make_nets(relative_config(41, 31, 32, 2, 2, joint_markers));
    perturb(nets);
    nets.train(false);
    ModelCard card;
    card.config = nets.config;
    const auto model = SolverModel::from_weights(card, train::export_weights(nets));
    auto am = torch::randn({B, 41, 3}) * 0.4, aj = torch::randn({B, 31, 3}) * 0.4;
    torch::Tensor ref;
    {
      torch::NoGradGuard ng;
      ref = nets.rotation->forward(am, aj);
    }
    std::vector<float> six(static_cast<size_t>(B) * 31 * 6);
    SolverModel::Workspace ws;
    model.rotation_forward(am.contiguous().data_ptr<float>(), aj.contiguous().data_ptr<float>(), B, six.data(), ws);
    const double scale = ref.abs().max().item<double>();
    const double err = max_abs(ref, torch::from_blob(six.data(), {B, 31, 6}));
    std::printf("relative rotation net (joint markers %d): max |6D| %.3f, max error %.2e\n", joint_markers, scale, err);
    EXPECT_LT(err, 1e-5 * std::max(1.0, scale)) << joint_markers;
  }
  // Off: the positions themselves.
  torch::manual_seed(4);
  auto m = torch::randn({B, 20, 3}), p = torch::randn({B, 12, 3});
  train::RotationNet plain(small_config(20, 12, 32, 1, 1));
  EXPECT_TRUE(torch::equal(plain->rotation_input(m, p).joints, p));
}

TEST(PositionNet, OccludedTokenIsUsed) {
  torch::NoGradGuard ng;
  torch::manual_seed(5);
  const int K = 12, J = 6;
  for (int depth : {2, 0}) {
    auto cfg = small_config(K, J, 32, depth, 1);
    auto nets = train::make_nets(cfg);
    perturb(nets);
    auto x = torch::randn({2, K, 3}) * 0.3;
    auto vis = torch::ones({2, K}, torch::kBool);
    vis[0][3] = false;  // frame 0: marker 3 occluded; frame 1: all visible
    vis[0][7] = false;
    auto a = nets.position->forward(x, vis);
    nets.position->occluded_token.add_(torch::randn_like(nets.position->occluded_token));
    auto b = nets.position->forward(x, vis);
    auto dm = (a.markers - b.markers).abs().amax(-1);  // [2,K]
    auto dj = (a.joints - b.joints).abs().amax(-1);    // [2,J]
    // All-visible frame: the token plays no part.
    EXPECT_EQ(dm[1].max().item<float>(), 0.0f);
    EXPECT_EQ(dj[1].max().item<float>(), 0.0f);
    // The occluded markers' outputs depend on it.
    EXPECT_GT(dm[0][3].item<float>(), 1e-3);
    EXPECT_GT(dm[0][7].item<float>(), 1e-3);
    if (depth == 0) {
      // Without attention it reaches nothing else.
      EXPECT_EQ(dm[0][0].item<float>(), 0.0f);
      EXPECT_EQ(dj[0].max().item<float>(), 0.0f);
    } else {
      // Through attention it reaches the visible markers and the joints.
      EXPECT_GT(dm[0][0].item<float>(), 1e-5);
      EXPECT_GT(dj[0].max().item<float>(), 1e-5);
    }
    // A zero placeholder in the input positions is never what the net sees:
    // changing an occluded marker's input position changes nothing.
    auto x2 = x.clone();
    x2[0][3] = torch::tensor({5.0f, 5.0f, 5.0f});
    auto c = nets.position->forward(x2, vis);
    EXPECT_EQ(max_abs(c.markers, b.markers), 0.0);
  }
}

TEST(Pipeline, AllMissingFrameIsFlagged) {
  torch::NoGradGuard ng;
  auto cfg = small_config(12, 6, 16, 1, 1);
  auto nets = train::make_nets(cfg);
  auto b = random_batch(3, 12, 0.2, 1);
  b.visible[1].fill_(false);
  b.visible[0][0] = true;
  b.visible[2][0] = true;
  auto out = train::solve(nets, b.markers, b.visible);
  EXPECT_TRUE(out.valid[0].item<bool>());
  EXPECT_FALSE(out.valid[1].item<bool>());
  EXPECT_TRUE(out.valid[2].item<bool>());
  EXPECT_TRUE(torch::isfinite(out.joints).all().item<bool>());
  // Eigen: flagged, not garbage.
  ModelCard card;
  card.config = cfg;
  auto model = SolverModel::from_weights(card, train::export_weights(nets));
  auto m = b.markers.contiguous();
  auto v = b.visible.to(torch::kUInt8).contiguous();
  SolverModel::Workspace ws;
  SolverModel::Output o;
  model.solve(reinterpret_cast<const Vec3f*>(m.data_ptr<float>()) + 12, v.data_ptr<std::uint8_t>() + 12, o, ws);
  EXPECT_FALSE(o.valid);
  for (const auto& p : o.joints) EXPECT_TRUE(p.isZero());
}

TEST(Losses, RotationHelpersMatchCore) {
  torch::manual_seed(8);
  auto six = torch::randn({5, 6}, torch::kDouble);
  auto R = train::rotation_from_6d(six);
  auto Rb = train::rotation_from_6d(torch::randn({5, 6}, torch::kDouble));
  auto ang = train::geodesic_angle(R, Rb);
  for (int i = 0; i < 5; ++i) {
    Rot6 s;
    for (int a = 0; a < 6; ++a) s[a] = six[i][a].item<double>();
    Mat3 Rc = rotation_from_6d(s), Rt, Rbt;
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) {
        Rt(a, c) = R[i][a][c].item<double>();
        Rbt(a, c) = Rb[i][a][c].item<double>();
      }
    EXPECT_LT((Rc - Rt).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_NEAR(ang[i].item<double>(), geodesic_angle(Rt, Rbt), 1e-6);
  }
  // Loss at the truth is ~0 with a finite gradient.
  auto x = train::rotation_from_6d(six).detach();
  auto p = six.clone().requires_grad_(true);
  auto l = train::rotation_loss(p, x);
  l.backward();
  EXPECT_LT(l.item<double>(), 1e-5);
  EXPECT_TRUE(torch::isfinite(p.grad()).all().item<bool>());
}

TEST(Losses, PositionLossSplitsOccludedVisibleAndJoints) {
  train::PositionNetImpl::Output pred{torch::zeros({1, 4, 3}), torch::zeros({1, 2, 3})};
  auto gm = torch::tensor({1.f, 0.f, 0.f, 0.f, 2.f, 0.f, 0.f, 0.f, 3.f, 4.f, 0.f, 0.f}).view({1, 4, 3});
  auto gj = torch::tensor({0.f, 0.f, 1.f, 0.f, 0.f, 3.f}).view({1, 2, 3});
  auto vis = torch::tensor({1, 0, 1, 0}).view({1, 4}).to(torch::kBool);
  auto l = train::position_loss(pred, gm, gj, vis);
  EXPECT_NEAR(l.occluded.item<float>(), 3.0, 1e-6);  // (2 + 4) / 2
  EXPECT_NEAR(l.visible.item<float>(), 2.0, 1e-6);   // (1 + 3) / 2
  EXPECT_NEAR(l.joints.item<float>(), 2.0, 1e-6);
  EXPECT_NEAR(l.total.item<float>(), 3 + 2 + 2 * 2, 1e-6);
  auto none = train::position_loss(pred, gm, gj, torch::ones({1, 4}, torch::kBool));
  EXPECT_EQ(none.occluded.item<float>(), 0.0f);
}

TEST(Augment, RotatesAboutZAndKeepsOccludedAtZero) {
  torch::manual_seed(2);
  train::AugmentBatch b;
  b.input_markers = torch::randn({4, 5, 3});
  b.visible = torch::rand({4, 5}) > 0.3;
  b.input_markers = torch::where(b.visible.unsqueeze(-1), b.input_markers, torch::zeros_like(b.input_markers));
  b.clean_markers = torch::randn({4, 5, 3});
  b.joints = torch::randn({4, 3, 3});
  b.rotations = train::rotation_from_6d(torch::randn({4, 3, 6}));
  auto a = train::augment_rotate_z(b);
  // Pairwise distances and heights kept (no Z translation by default).
  auto d0 = torch::cdist(b.clean_markers, b.joints), d1 = torch::cdist(a.clean_markers, a.joints);
  EXPECT_LT(max_abs(d0, d1), 1e-5);
  EXPECT_LT(max_abs(b.joints.select(-1, 2), a.joints.select(-1, 2)), 1e-6);
  auto occ = b.visible.logical_not().unsqueeze(-1).expand({4, 5, 3});
  EXPECT_EQ(a.input_markers.masked_select(occ).abs().sum().item<float>(), 0.0f);
  // Rotations stay rotations and move with the same R.
  auto RtR = torch::matmul(a.rotations.transpose(-2, -1), a.rotations);
  EXPECT_LT(max_abs(RtR, torch::eye(3).expand({4, 3, 3, 3})), 1e-5);
}

TEST(Training, OverfitsEightFrames) {
  torch::manual_seed(11);
  const int K = 16, J = 8, B = 8;
  auto cfg = small_config(K, J, 32, 2, 1);
  auto nets = train::make_nets(cfg);
  // Synthetic bodies: joints around a root, markers near joints.
  auto root = torch::randn({B, 1, 3}) * 0.5;
  auto joints = root + torch::randn({B, J, 3}) * 0.3;
  auto attach = torch::arange(K) % J;
  auto clean = joints.index_select(1, attach) + torch::randn({B, K, 3}) * 0.05;
  auto visible = torch::rand({B, K}) > 0.25;
  auto input = torch::where(visible.unsqueeze(-1), clean + torch::randn({B, K, 3}) * 0.01, torch::zeros_like(clean));
  auto rots = train::rotation_from_6d(torch::randn({B, J, 6}));
  auto cb = train::centre_batch(input, visible);
  auto c = cb.centres.unsqueeze(1);
  auto align = train::align_batch(clean, cfg);
  auto al_m = train::apply_alignment(align, clean), al_j = train::apply_alignment(align, joints);
  auto al_R = train::rotations_to_aligned(align, rots);
  torch::optim::Adam opt(nets.parameters(), torch::optim::AdamOptions(3e-3));
  auto step_loss = [&] {
    auto pos = nets.position->forward(cb.markers, cb.usable);
    auto pl = train::position_loss(pos, clean - c, joints - c, cb.usable);
    auto rl = train::rotation_loss(nets.rotation->forward(al_m, al_j), al_R);
    return pl.total + rl;
  };
  double first = 0, last = 0;
  auto t0 = std::chrono::steady_clock::now();
  for (int step = 0; step < 200; ++step) {
    opt.zero_grad();
    auto loss = step_loss();
    if (step == 0) first = loss.item<double>();
    loss.backward();
    opt.step();
  }
  {
    torch::NoGradGuard ng;
    last = step_loss().item<double>();
  }
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("overfit: loss %.4f -> %.4f in 200 steps (%.1f s)\n", first, last, secs);
  EXPECT_LT(last, first / 5);
}

TEST(ModelFiles, SaveLoadRoundTripAndEigenLoad) {
  torch::NoGradGuard ng;
  auto cfg = small_config(12, 6, 16, 1, 1);
  auto nets = train::make_nets(cfg);
  perturb(nets);
  ModelCard card;
  card.command = "test";
  card.training_time_s = 1.5;
  card.data = Json{{"shards", 0}};
  auto dir = test::temp_dir("train_model");
  train::save_model(dir, nets, card);
  ModelCard back;
  auto nets2 = train::load_model(dir, &back);
  EXPECT_EQ(back.command, "test");
  auto b = random_batch(4, 12, 0.2, 7);
  auto o1 = train::solve(nets, b.markers, b.visible);
  auto o2 = train::solve(nets2, b.markers, b.visible);
  EXPECT_EQ(max_abs(o1.joints, o2.joints), 0.0);
  EXPECT_EQ(max_abs(o1.rotations, o2.rotations), 0.0);
  auto npz = read_npz(model_weights_path(dir));
  EXPECT_TRUE(npz.count("position.blocks.0.qkv.weight"));
  EXPECT_TRUE(npz.count("rotation.joint_embed_in.weight"));
  auto model = SolverModel::load(dir);
  EXPECT_EQ(model.num_joints(), 6);
}

TEST(RotationNet, ResidualDropoutOnlyWhileTraining) {
  torch::NoGradGuard ng;
  auto cfg = small_config(12, 6, 16, 1, 2);
  torch::manual_seed(5);
  auto nets = train::make_nets(cfg);
  perturb(nets);
  auto markers = torch::randn({3, 12, 3}), joints = torch::randn({3, 6, 3});
  nets.rotation->eval();
  const auto plain = nets.rotation->forward(markers, joints);
  train::set_block_dropout(nets.rotation->blocks, 0.3);
  for (const auto& m : *nets.rotation->blocks) EXPECT_EQ(m->as<train::BlockImpl>()->dropout, 0.3);
  // Inference never drops: the same output as without dropout.
  EXPECT_EQ(max_abs(nets.rotation->forward(markers, joints), plain), 0.0);
  nets.rotation->train();
  const auto a = nets.rotation->forward(markers, joints), b = nets.rotation->forward(markers, joints);
  EXPECT_GT(max_abs(a, plain), 1e-4);
  EXPECT_GT(max_abs(a, b), 1e-4);
  // Without dropout, training mode is deterministic again.
  train::set_block_dropout(nets.rotation->blocks, 0.0);
  EXPECT_EQ(max_abs(nets.rotation->forward(markers, joints), plain), 0.0);
  EXPECT_THROW(train::set_block_dropout(nets.rotation->blocks, 1.0), Error);
  EXPECT_THROW(train::set_block_dropout(nets.rotation->blocks, -0.1), Error);
}

TEST(ModelFiles, GrownModelStartsAsTheInitAndThenLearns) {
  auto cfg = small_config(12, 6, 16, 1, 2);
  auto nets = train::make_nets(cfg);
  perturb(nets);
  auto dir = test::temp_dir("train_model_grow");
  train::save_model(dir, nets, ModelCard{});
  SolverConfig grown = cfg;
  grown.depth = 3;
  grown.rot_depth = 3;
  auto big = train::load_grown_model(dir, grown);
  EXPECT_EQ(big.position->blocks->size(), 3u);
  EXPECT_EQ(big.rotation->blocks->size(), 3u);
  auto b = random_batch(4, 12, 0.2, 9);
  {
    torch::NoGradGuard ng;
    auto o1 = train::solve(nets, b.markers, b.visible);
    auto o2 = train::solve(big, b.markers, b.visible);
    EXPECT_LT(max_abs(o1.markers, o2.markers), 1e-6);
    EXPECT_LT(max_abs(o1.joints, o2.joints), 1e-6);
    EXPECT_LT(max_abs(o1.rotations, o2.rotations), 1e-6);
  }
  // The init's weights are there; the new blocks' outputs are zero, their
  // inputs are not (or they could never learn).
  const auto w = train::export_weights(big);
  EXPECT_EQ(w.at("position.blocks.0.fc1.weight").data, read_npz(model_weights_path(dir)).at("position.blocks.0.fc1.weight").data);
  for (const std::string net : {"position.blocks.1.", "position.blocks.2.", "rotation.blocks.2."}) {
    for (const std::string zero : {"proj.weight", "proj.bias", "fc2.weight", "fc2.bias"}) {
      const auto v = w.at(net + zero).to_floats();
      EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](float x) { return x == 0.0f; })) << net + zero;
    }
    const auto q = w.at(net + "qkv.weight").to_floats();
    EXPECT_TRUE(std::any_of(q.begin(), q.end(), [](float x) { return x != 0.0f; })) << net;
  }
  // One gradient step moves the new blocks off the identity.
  auto gt = torch::eye(3).expand({4, 6, 3, 3});
  auto out = train::solve(big, b.markers, b.visible);
  auto loss = train::rotation_loss(out.six, gt) + out.joints.abs().mean();
  loss.backward();
  torch::optim::SGD sgd(big.parameters(), 0.1);
  sgd.step();
  const auto after = train::export_weights(big);
  for (const std::string key : {"position.blocks.2.fc2.weight", "rotation.blocks.2.proj.weight"}) {
    const auto v = after.at(key).to_floats();
    EXPECT_TRUE(std::any_of(v.begin(), v.end(), [](float x) { return x != 0.0f; })) << key;
  }
  // Only depth may change, and only upwards.
  SolverConfig wider = grown;
  wider.width = 32;
  EXPECT_THROW(train::load_grown_model(dir, wider), Error);
  SolverConfig shallower = cfg;
  shallower.rot_depth = 1;
  EXPECT_THROW(train::load_grown_model(dir, shallower), Error);
}

}  // namespace
}  // namespace omc
