// Learned baselines and ablations (train/baseline_nets.hpp,
// train/baseline_training.hpp): shapes, the occlusion mechanism of each
// architecture, short trainings that lower the loss, save -> eval round
// trip, the card's arch and the refusal of an unknown one.
#include <gtest/gtest.h>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/train/baseline_nets.hpp"
#include "openmocap/train/baseline_training.hpp"
#include "test_data.hpp"
#include "train_fixtures.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using train::ArchNets;

SolverConfig small_config(int K = 10, int J = 6) { return test::synthetic_config(K, J, 16, 1, 1, 2); }

train::ArchOptions small_options() {
  train::ArchOptions o;
  o.dense_width = 32;
  o.dense_blocks = 2;
  o.head_hidden = 24;
  return o;
}

const std::vector<std::string> kArchs = {"denoiser", "no-chain", "coupled"};

double max_abs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

TEST(BaselineNets, ForwardShapesOfEveryArch) {
  const auto c = small_config();
  for (const auto& arch : kArchs) {
    torch::manual_seed(1);
    ArchNets n = train::make_arch_nets(arch, c, small_options());
    EXPECT_FALSE(n.parameters().empty()) << arch;
    auto m = torch::randn({5, 10, 3}) * 0.3;
    auto v = torch::rand({5, 10}) > 0.3;
    auto o = n.forward(m, v);
    EXPECT_EQ(o.markers.sizes(), (std::vector<int64_t>{5, 10, 3})) << arch;
    EXPECT_EQ(o.joints.sizes(), (std::vector<int64_t>{5, 6, 3})) << arch;
    EXPECT_EQ(o.rotations.sizes(), (std::vector<int64_t>{5, 6, 3, 3})) << arch;
    // Proper rotations.
    auto RtR = torch::matmul(o.rotations.transpose(-2, -1), o.rotations);
    EXPECT_LT(max_abs(RtR, torch::eye(3).expand_as(RtR)), 1e-4) << arch;
    // World frame solve: finite, and a frame with no marker is flagged.
    auto w = m + torch::tensor({1.f, 2.f, 0.9f});
    auto v2 = v.clone();
    v2[2].fill_(false);
    auto s = train::solve(n, w, v2);
    EXPECT_TRUE(torch::isfinite(s.joints).all().item<bool>()) << arch;
    EXPECT_FALSE(s.valid[2].item<bool>()) << arch;
    EXPECT_TRUE(s.valid[0].item<bool>()) << arch;
  }
  // The coupled net has depth + rot_depth blocks, the no-chain its own
  // rotation net.
  EXPECT_EQ(train::make_arch_nets("coupled", c).coupled->blocks->size(), 2u);
  EXPECT_TRUE(train::make_arch_nets("no-chain", c).rotation);
  EXPECT_THROW(train::make_arch_nets("openmocap", c), Error);
  EXPECT_THROW(train::make_arch_nets("bogus", c), Error);
}

TEST(BaselineNets, OccludedValuesAreIgnoredAndTheMaskMatters) {
  const auto c = small_config();
  torch::manual_seed(2);
  auto m = torch::randn({3, 10, 3}) * 0.3;
  auto v = torch::ones({3, 10}, torch::kBool);
  v.index_put_({torch::indexing::Slice(), 4}, false);
  auto m2 = m.clone();
  m2.index_put_({torch::indexing::Slice(), 4}, 7.0);  // garbage where occluded
  for (const auto& arch : kArchs) {
    torch::manual_seed(3);
    ArchNets n = train::make_arch_nets(arch, c, small_options());
    n.train(false);
    torch::NoGradGuard ng;
    auto a = n.forward(m, v), b = n.forward(m2, v);
    EXPECT_EQ(max_abs(a.joints, b.joints), 0.0) << arch;
    EXPECT_EQ(max_abs(a.rotations, b.rotations), 0.0) << arch;
    // Marking the marker visible (same values) changes the output: the
    // visibility channel (denoiser) or the occluded token (others) is used.
    auto all = torch::ones({3, 10}, torch::kBool);
    auto d = n.forward(m, all);
    EXPECT_GT(max_abs(a.joints, d.joints), 1e-6) << arch;
  }
  // Denoiser: the input is exactly [markers zeroed where occluded | mask]:
  // an occluded marker at the origin with mask 0 differs from a visible one
  // at the origin only through the mask channel.
  {
    torch::manual_seed(4);
    ArchNets n = train::make_arch_nets("denoiser", c, small_options());
    torch::NoGradGuard ng;
    auto z = m.clone();
    z.index_put_({torch::indexing::Slice(), 4}, 0.0);
    auto all = torch::ones({3, 10}, torch::kBool);
    auto a = n.denoiser->forward(z, v), b = n.denoiser->forward(z, all);
    const auto K = 10;
    // By hand: in([markers zeroed | mask]) -> x += relu(fc(x)) -> head(relu(x)).
    auto x = n.denoiser->in(torch::cat({z.reshape({3, 3 * K}), v.to(torch::kFloat)}, 1));
    for (const auto& fc : *n.denoiser->fcs) x = x + torch::relu(fc->as<torch::nn::LinearImpl>()->forward(x));
    auto y = n.denoiser->head(torch::relu(x));
    EXPECT_LT(max_abs(y.slice(1, 3 * K, 3 * K + 3 * 6).reshape({3, 6, 3}), a.joints), 1e-6);
    EXPECT_LT(max_abs(y.slice(1, 0, 3 * K).reshape({3, K, 3}), a.markers), 1e-6);
    EXPECT_GT(max_abs(a.joints, b.joints), 1e-6);
  }
  // No-chain and coupled: changing the occluded token changes the outputs
  // of frames with an occluded marker only.
  for (const std::string arch : {"no-chain", "coupled"}) {
    torch::manual_seed(5);
    ArchNets n = train::make_arch_nets(arch, c, small_options());
    torch::NoGradGuard ng;
    auto vv = v.clone();
    vv[0].fill_(true);  // frame 0 fully visible
    auto a = n.forward(m, vv);
    auto& tok = arch == "no-chain" ? n.no_chain->occluded_token : n.coupled->occluded_token;
    tok.add_(torch::randn_like(tok));
    auto b = n.forward(m, vv);
    EXPECT_EQ(max_abs(a.joints[0], b.joints[0]), 0.0) << arch;
    EXPECT_GT(max_abs(a.joints[1], b.joints[1]), 1e-6) << arch;
  }
}

using test::csv_losses;
using test::tiny_dataset;

TrainOptions tiny_options(const fs::path& out, const std::string& arch) {
  // Larger batches and more steps than the solver's fixture: every arch
  // must lower its loss within them.
  TrainOptions o = test::tiny_train_options(out, arch);
  o.dense_width = 64, o.dense_blocks = 2, o.head_hidden = 32;
  o.batch = 16, o.epoch_steps = 8, o.epochs = 3, o.lr = 2e-3;
  return o;
}

TEST(BaselineTraining, EveryArchLowersTheLossAndRecordsItsArch) {
  for (const auto& arch : kArchs) {
    const fs::path out = test::temp_dir("baseline_train_" + arch);
    const TrainSummary s = run_training(tiny_options(out, arch));
    EXPECT_EQ(s.steps, 24) << arch;
    const auto losses = csv_losses(out / "log.csv");
    ASSERT_EQ(losses.size(), 3u) << arch;
    EXPECT_LT(losses.back(), losses.front()) << arch;
    EXPECT_TRUE(s.val.contains("jpe_cm")) << arch;
    const ModelCard card = read_model_files(out / "model").card;
    EXPECT_EQ(card.extra["arch"], arch);
    EXPECT_EQ(train::card_arch(card, "model.json"), arch);
    EXPECT_EQ(card.extra["arch_options"]["dense_width"], 64);
    // The Eigen solver does not pretend to load it.
    EXPECT_THROW(SolverModel::load(out / "model"), Error) << arch;
  }
}

TEST(BaselineTraining, BadOptionsAreRefused) {
  TrainOptions o = tiny_options(test::temp_dir("baseline_bad"), "bogus");
  EXPECT_THROW(run_training(o), Error);
  o.arch = "denoiser";
  o.stage = "position";
  EXPECT_THROW(run_training(o), Error);
  o.stage = "both";
  o.resume = true;
  EXPECT_THROW(run_training(o), Error);
}

TEST(BaselineEval, SaveThenEvalMatchesInMemoryAndUnknownArchIsRefused) {
  // The layout and skeleton of the fixture, from a one-epoch run.
  TrainOptions t = tiny_options(test::temp_dir("baseline_cfg"), "denoiser");
  t.epochs = 1;
  t.epoch_steps = 1;
  run_training(t);
  const SolverConfig cfg = read_model_files(t.out / "model").card.config;
  EvalOptions eo;
  eo.split = "val";
  eo.progress = false;
  eo.max_frames_per_shard = 12;
  fs::path denoiser_dir;
  for (const auto& arch : kArchs) {
    torch::manual_seed(11);
    ArchNets n = train::make_arch_nets(arch, cfg, small_options());
    n.train(false);
    BatchSolver solver = [&](const Vec3f* m, const std::uint8_t* v, int f, std::vector<SolverModel::Output>& out) {
      train::solve_frames(n, m, v, f, out);
    };
    const Json mem = evaluate_datasets(cfg, solver, {tiny_dataset()}, eo);
    const fs::path dir = test::temp_dir("baseline_rt_" + arch);
    train::save_arch_model(dir, n, ModelCard{});
    if (arch == "denoiser") denoiser_dir = dir;
    const Json disk = evaluate_model_dir(dir, {tiny_dataset()}, eo);
    EXPECT_EQ(disk["arch"], arch);
    ASSERT_TRUE(mem["jpe_cm"].is_number()) << arch;
    EXPECT_GT(mem["frames"].get<int>(), 0);
    EXPECT_EQ(mem["frames"], disk["frames"]) << arch;
    EXPECT_NEAR(mem["jpe_cm"].get<double>(), disk["jpe_cm"].get<double>(), 1e-9) << arch;
    EXPECT_NEAR(mem["joe_deg"].get<double>(), disk["joe_deg"].get<double>(), 1e-9) << arch;
    EXPECT_NEAR(mem["marker_occluded_cm"].get<double>(), disk["marker_occluded_cm"].get<double>(), 1e-9) << arch;
    EXPECT_EQ(mem["per_joint"].size(), static_cast<size_t>(cfg.num_joints()));
  }
  // An unknown arch in the card: one clear error naming the card.
  const fs::path dir = denoiser_dir;
  Json card = load_json(model_card_path(dir));
  card["extra"]["arch"] = "transformer-xl";
  save_json(model_card_path(dir), card);
  try {
    evaluate_model_dir(dir, {tiny_dataset()}, eo);
    FAIL() << "no error for an unknown arch";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("transformer-xl"), std::string::npos) << w;
    EXPECT_NE(w.find("model.json"), std::string::npos) << w;
  }
  // The CLI: `openmocap eval` refuses it in one line and exit status 1.
  auto r = test::run_command("\"" + test::cli_path().string() + "\" eval --no-progress --model \"" + dir.string() +
                             "\" --data \"" + tiny_dataset().string() + "\"");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("unknown architecture"), std::string::npos) << r.output;
  // A missing parameter is named.
  card["extra"]["arch"] = "coupled";
  save_json(model_card_path(dir), card);
  EXPECT_THROW(evaluate_model_dir(dir, {tiny_dataset()}, eo), Error);
  // No arch in the card = the shipped solver's convention.
  EXPECT_EQ(train::card_arch(ModelCard{}, "x"), "openmocap");
}

TEST(BaselineCli, TrainWithArchThenEvalJson) {
  const fs::path out = test::temp_dir("baseline_cli");
  const std::string cli = "\"" + test::cli_path().string() + "\"";
  const std::string data = "\"" + tiny_dataset().string() + "\"";
  auto r = test::run_command(cli + " train --arch no-chain --data " + data + " --out \"" + out.string() +
                             "\" --width 16 --depth 1 --rot-depth 1 --heads 2 --batch 8 --epoch-steps 2 --epochs 1"
                             " --threads 1 --val-frames 10 --head-hidden 16 --no-progress");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(load_json(model_card_path(out / "model"))["extra"]["arch"], "no-chain");
  EXPECT_EQ(load_json(model_card_path(out / "model"))["extra"]["arch_options"]["head_hidden"], 16);
  const fs::path js = out / "eval.json";
  r = test::run_command(cli + " eval --no-progress --split val --model \"" + (out / "model").string() + "\" --data " +
                        data + " --json \"" + js.string() + "\"");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = load_json(js);
  EXPECT_EQ(j["arch"], "no-chain");
  EvalOptions eo;
  eo.split = "val";
  eo.progress = false;
  const Json lib = evaluate_model_dir(out / "model", {tiny_dataset()}, eo);
  // Thread counts differ (float sums in another order): agree to float precision.
  EXPECT_NEAR(j["jpe_cm"].get<double>(), lib["jpe_cm"].get<double>(), 1e-4);
  EXPECT_NEAR(j["joe_deg"].get<double>(), lib["joe_deg"].get<double>(), 1e-4);
  r = test::run_command(cli + " train --arch bogus --data " + data + " --out \"" + out.string() + "\" --epochs 1");
  EXPECT_NE(r.exit_code, 0) << r.output;
}

}  // namespace
}  // namespace omc
