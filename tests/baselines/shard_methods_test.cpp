// The sequence baselines on dataset shards (baselines/shard_methods.hpp) and
// the neighbour-fill network (baselines/neighbour_fill_net.hpp) on the tiny
// synthetic dataset of the train tests: subjects from a shard, IK and hybrid
// scored by evaluate_datasets, the fill hook seen by training, the eval path
// and the CLI. Needs libtorch (the train module) like the dataset fixture.
#if OPENMOCAP_HAVE_TORCH
#include <gtest/gtest.h>

#include <algorithm>

#include "../train/train_fixtures.hpp"
#include "openmocap/baselines/neighbour_fill_net.hpp"
#include "openmocap/baselines/shard_methods.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/train/baseline_training.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using test::tiny_dataset;

Shard test_shard(std::string* name = nullptr) {
  ShardReader r(tiny_dataset());
  const int i = r.split("test").at(0);
  if (name) *name = (r.dir() / r.entries()[i].file).string();
  return r.load(i);
}

TEST(ShardMethods, SubjectsFromAShard) {
  const Shard s = test_shard();
  ShardSubjectOptions o;
  o.source = SubjectSource::Rest;
  const SubjectModel rest = shard_subject(s, "cmu41", o);
  o.source = SubjectSource::GroundTruth;
  const SubjectModel gt = shard_subject(s, "cmu41", o);
  ASSERT_EQ(gt.markers(), s.markers);
  ASSERT_EQ(gt.joints(), s.joints);
  // The ground-truth bones are the rest pose's (same body) to a millimetre.
  for (int j = 1; j < gt.joints(); ++j)
    EXPECT_NEAR(gt.skeleton.offset(j).norm(), rest.skeleton.offset(j).norm(), 1e-3) << gt.skeleton.name(j);
  EXPECT_EQ(gt.report["source"], "ground_truth");
  o.source = SubjectSource::Markers;  // no template given
  EXPECT_THROW(shard_subject(s, "cmu41", o), Error);
  EXPECT_THROW(subject_source_from_name("bogus"), Error);
  const Take t = take_from_shard(s);
  for (size_t i = 0; i < t.visible.size(); ++i) EXPECT_EQ(t.visible[i] != 0, t.positions[i].allFinite());
}

TEST(ShardMethods, IkAndHybridScoreLikeTheNetwork) {
  const SolverModel model = SolverModel::load(default_model_dir());
  EvalOptions eo;
  eo.split = "test";
  eo.progress = false;
  ShardSubjectOptions so;
  ShardLog ik_log, hy_log;
  const Json net = evaluate_datasets(model, {tiny_dataset()}, eo);
  const Json ik = evaluate_datasets(model.config(), ik_shard_solver("cmu41", so, {}, &ik_log), {tiny_dataset()}, eo);
  const Json hy = evaluate_datasets(model.config(), hybrid_shard_solver(model, so, {}, &hy_log), {tiny_dataset()}, eo);
  // The same frames are scored.
  EXPECT_EQ(ik["frames"], net["frames"]);
  EXPECT_EQ(hy["frames"], net["frames"]);
  for (const Json* j : {&ik, &hy}) {
    ASSERT_TRUE((*j)["jpe_cm"].is_number());
    EXPECT_LT((*j)["jpe_cm"].get<double>(), 10.0);
  }
  ASSERT_EQ(hy_log.shards.size(), 1u);
  EXPECT_EQ(hy_log.shards[0]["method"], "hybrid");
  EXPECT_EQ(hy_log.shards[0]["frames"], 30);
  EXPECT_EQ(ik_log.shards[0]["method"], "ik");
  // A subset of frames: one output per requested frame, in that order; the
  // solution of frame 20 does not depend on asking for frame 5 too.
  const Shard s = test_shard();
  std::vector<SolverModel::Output> a, b;
  const ShardSolver h = hybrid_shard_solver(model, so);
  h(s, {20, 5}, a);
  h(s, {20}, b);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 1u);
  for (int j = 0; j < s.joints; ++j) EXPECT_TRUE(a[0].joints[j].isApprox(b[0].joints[j], 1e-9));
  EXPECT_THROW(h(s, {30}, a), Error);
}

TEST(NeighbourFillNet, FillShardCompletesTheInput) {
  std::string name;
  Shard s = test_shard(&name);
  const Shard before = s;
  NeighbourFillNetOptions o;
  const NeighbourFillResult r = fill_shard(s, o, name);
  std::int64_t hidden_before = 0, hidden_after = 0;
  std::vector<double> rigid_error;  // m, rigidly placed markers vs the clean ones
  for (size_t i = 0; i < s.visible.size(); ++i) {
    hidden_before += before.visible[i] ? 0 : 1;
    hidden_after += s.visible[i] ? 0 : 1;
    if (before.visible[i]) {  // observed markers are kept as they were
      ASSERT_TRUE(s.visible[i]);
      for (int a = 0; a < 3; ++a) ASSERT_EQ(s.M1[i * 3 + a], before.M1[i * 3 + a]);
    } else if (s.visible[i]) {  // filled: rigidly placed ones near the clean marker
      const Vec3 p(s.M1[i * 3], s.M1[i * 3 + 1], s.M1[i * 3 + 2]), m(s.M[i * 3], s.M[i * 3 + 1], s.M[i * 3 + 2]);
      ASSERT_TRUE(p.allFinite());
      // One shifted marker among a segment's visible ones can tilt the fit
      // within its RMS gate: bound the typical error tightly, each loosely.
      if (r.rule[i] == FillRule::Rigid) {
        rigid_error.push_back((p - m).norm());
        EXPECT_LT((p - m).norm(), 0.3) << i;
      }
    } else {
      for (int a = 0; a < 3; ++a) ASSERT_EQ(s.M1[i * 3 + a], 0.f);  // the shard convention
    }
  }
  ASSERT_GT(hidden_before, 0);
  ASSERT_FALSE(rigid_error.empty());
  std::nth_element(rigid_error.begin(), rigid_error.begin() + rigid_error.size() / 2, rigid_error.end());
  EXPECT_LT(rigid_error[rigid_error.size() / 2], 0.01);
  EXPECT_LT(hidden_after, hidden_before);
  EXPECT_EQ(hidden_after, r.count[static_cast<int>(FillRule::Unfilled)]);
  EXPECT_EQ(layout_of_markers(s.marker_names, name), "cmu41");
  EXPECT_THROW(layout_of_markers({"A", "B"}, "x.npz"), Error);
  EXPECT_THROW(NeighbourFillNetOptions::from_json(Json{{"interpolation", "spline"}}), Error);
  EXPECT_EQ(NeighbourFillNetOptions::from_json(o.to_json()).to_json(), o.to_json());
}

TEST(NeighbourFillNet, TrainingSeesFilledShardsAndEvalFillsFirst) {
  const fs::path out = test::temp_dir("nfill_train");
  TrainOptions t = test::tiny_train_options(out, "neighbour-fill");
  t.dense_width = 32;
  t.dense_blocks = 1;
  EXPECT_THROW(run_training(t), Error);  // no fill hook
  set_neighbour_fill_transform(t, NeighbourFillNetOptions{});
  // Wrap the hook: it must run on the train and the val shard, and what it
  // leaves is what the loop trains on (here: fewer hidden markers).
  std::int64_t calls = 0, hidden_in = 0, hidden_out = 0;
  const ShardTransform fill = t.shard_transform;
  t.shard_transform = [&](Shard& s, const std::string& name) {
    ++calls;
    for (auto v : s.visible) hidden_in += v ? 0 : 1;
    fill(s, name);
    for (auto v : s.visible) hidden_out += v ? 0 : 1;
  };
  const TrainSummary sum = run_training(t);
  EXPECT_EQ(calls, 2);
  EXPECT_LT(hidden_out, hidden_in);
  EXPECT_EQ(sum.steps, 6);
  const Json card = load_json(model_card_path(out / "model"));
  EXPECT_EQ(card["extra"]["arch"], "neighbour-fill");
  EXPECT_EQ(card["extra"]["shard_transform"]["subject"], "gt");
  // evaluate_model_dir refuses it (it cannot fill); the baselines' eval fills.
  EvalOptions eo;
  eo.split = "test";
  eo.progress = false;
  EXPECT_THROW(evaluate_model_dir(out / "model", {tiny_dataset()}, eo), Error);
  const Json r = evaluate_any_model(out / "model", {tiny_dataset()}, eo);
  EXPECT_EQ(r["arch"], "neighbour-fill");
  EXPECT_EQ(r["frames"], 30);
  ASSERT_TRUE(r["jpe_cm"].is_number());
  // Bad fill options in the card: an error naming it.
  {
    const fs::path bad = test::temp_dir("nfill_bad");
    fs::copy(out / "model", bad);
    Json c = load_json(model_card_path(bad));
    c["extra"]["shard_transform"]["interpolation"] = "spline";
    save_json(model_card_path(bad), c);
    try {
      load_neighbour_fill_model(bad);
      FAIL() << "no error for bad fill options";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("model.json"), std::string::npos) << e.what();
    }
  }
  // The same network on the unfilled markers gives other numbers: the fill is used.
  auto nets = train::load_arch_model(out / "model");
  const Json raw = evaluate_datasets(
      nets.config,
      BatchSolver([&](const Vec3f* m, const std::uint8_t* v, int n, std::vector<SolverModel::Output>& o) {
        train::solve_frames(nets, m, v, n, o);
      }),
      {tiny_dataset()}, eo);
  EXPECT_NE(raw["jpe_cm"].get<double>(), r["jpe_cm"].get<double>());
}

TEST(NeighbourFillNet, Cli) {
  const fs::path out = test::temp_dir("nfill_cli");
  const std::string cli = "\"" + test::cli_path().string() + "\"";
  const std::string data = "\"" + tiny_dataset().string() + "\"";
  auto r = test::run_command(cli + " train --arch neighbour-fill --fill-subject rest --data " + data + " --out \"" +
                             out.string() + "\" --dense-width 32 --dense-blocks 1 --batch 8 --epoch-steps 2 --epochs 1"
                             " --threads 1 --val-frames 10 --no-progress");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(load_json(model_card_path(out / "model"))["extra"]["shard_transform"]["subject"], "rest");
  const fs::path js = out / "eval.json";
  r = test::run_command(cli + " eval --no-progress --split test --model \"" + (out / "model").string() + "\" --data " +
                        data + " --json \"" + js.string() + "\"");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(load_json(js)["arch"], "neighbour-fill");
  EXPECT_EQ(load_json(js)["neighbour_fill"]["subject"], "rest");
}

}  // namespace
}  // namespace omc
#endif
