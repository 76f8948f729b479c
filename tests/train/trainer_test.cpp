// Trainer (tiny runs on a tiny in-memory-generated dataset: log, state,
// checkpoint resume, determinism, export that the Eigen solver loads),
// evaluation buckets, and the take-solving helpers (label mapping, BVH
// skeleton and motion from a solution).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/train/evaluation.hpp"
#include "openmocap/train/trainer.hpp"
#include "test_data.hpp"
#include "train_fixtures.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

using test::csv_rows;
using test::tiny_dataset;
TrainOptions tiny_options(const fs::path& out) { return test::tiny_train_options(out); }

/// Runs scripts/NAME with python3 on these arguments, quietly; its exit status.
int run_script(const std::string& name, const std::vector<fs::path>& args) {
  std::string command = "python3 ";
  command.append((test::source_dir() / "scripts" / name).string());
  for (const fs::path& a : args) command.append(" ").append(a.string());
  return std::system(command.append(" > /dev/null 2>&1").c_str());
}

TEST(Evaluation, OcclusionBuckets) {
  // More than half of the frames over 20 % -> the 20 % group.
  EXPECT_EQ(sequence_bucket({0.25, 0.3, 0.21, 0.0}), 4);
  // Exactly half is not more than half.
  EXPECT_EQ(sequence_bucket({0.25, 0.3, 0.0, 0.0}), 0);
  EXPECT_EQ(sequence_bucket({0.12, 0.12, 0.3, 0.0}), 2);
  EXPECT_EQ(sequence_bucket({0.06, 0.06, 0.06}), 1);
  EXPECT_EQ(sequence_bucket({}), 0);
  EXPECT_EQ(frame_bucket(0.0), 0);
  EXPECT_EQ(frame_bucket(0.049), 0);
  EXPECT_EQ(frame_bucket(0.05), 1);
  EXPECT_EQ(frame_bucket(0.17), 3);
  EXPECT_EQ(frame_bucket(1.0), 4);
  EXPECT_EQ(sequence_bucket_names().size(), 5u);
}

TEST(Evaluation, ShardSolverInputHidesOccludedMarkers) {
  // The stored M1 of a hidden marker (zero in synth shards, anything here)
  // must never reach the solver: it becomes NaN, in the order of `frames`.
  Shard s;
  s.allocate(3, 2, 1);
  for (size_t i = 0; i < s.M1.size(); ++i) s.M1[i] = static_cast<float>(i) + 0.5f;
  s.visible = {1, 0, 0, 1, 1, 1};  // frame 0: k0 seen; frame 1: k1 seen; frame 2: both
  const std::vector<int> frames = {2, 0, 1};
  std::vector<Vec3f> m;
  std::vector<std::uint8_t> vis;
  shard_solver_input(s, frames.data(), 3, m, vis);
  ASSERT_EQ(m.size(), 6u);
  ASSERT_EQ(vis.size(), 6u);
  EXPECT_EQ(vis, (std::vector<std::uint8_t>{1, 1, 1, 0, 0, 1}));
  EXPECT_EQ(m[0], Vec3f(12.5f, 13.5f, 14.5f));  // frame 2, marker 0
  EXPECT_EQ(m[1], Vec3f(15.5f, 16.5f, 17.5f));  // frame 2, marker 1
  EXPECT_EQ(m[2], Vec3f(0.5f, 1.5f, 2.5f));     // frame 0, marker 0
  EXPECT_TRUE(m[3].array().isNaN().all());      // frame 0, marker 1 hidden
  EXPECT_TRUE(m[4].array().isNaN().all());      // frame 1, marker 0 hidden
  EXPECT_EQ(m[5], Vec3f(9.5f, 10.5f, 11.5f));   // frame 1, marker 1
  const std::vector<int> bad = {3};
  EXPECT_THROW(shard_solver_input(s, bad.data(), 1, m, vis), Error);
}

// --grow-blocks: a deeper model that starts as the init; each stage grows
// the net it trains, the other net is loaded as it was.
TEST(Trainer, GrowBlocksDeepensTheTrainedNetsOnly) {
  const fs::path a = test::temp_dir("trainer_grow_init");
  run_training(tiny_options(a));
  const SolverConfig c0 = SolverModel::load(a / "model").config();
  const NpzArchive w0 = read_npz(a / "model" / "model.npz");
  // The net a stage trains moved; the other is the init's, bit for bit.
  auto expect_only_trained = [&](const NpzArchive& w, const std::string& frozen, const std::string& trained) {
    EXPECT_EQ(w0.at(frozen).data, w.at(frozen).data) << frozen;
    EXPECT_NE(w0.at(trained).data, w.at(trained).data) << trained;
  };

  TrainOptions rot = tiny_options(test::temp_dir("trainer_grow_rot"));
  rot.stage = "rotation";
  rot.epochs = 1;
  rot.grow_blocks = 2;
  EXPECT_THROW(run_training(rot), Error);  // needs --init
  rot.init = a / "model";
  rot.fresh_rotation = true;
  EXPECT_THROW(run_training(rot), Error);  // one or the other
  rot.fresh_rotation = false;
  run_training(rot);
  const SolverConfig cr = SolverModel::load(rot.out / "model").config();
  EXPECT_EQ(cr.rot_depth, c0.rot_depth + 2);
  EXPECT_EQ(cr.depth, c0.depth);
  const NpzArchive wr = read_npz(rot.out / "model" / "model.npz");
  expect_only_trained(wr, "position.joint_head.weight", "rotation.head.weight");
  EXPECT_TRUE(wr.count("rotation.blocks." + std::to_string(c0.rot_depth + 1) + ".proj.weight"));
  EXPECT_EQ(load_json(rot.out / "model" / "model.json")["extra"]["init"].value("grown_blocks", 0), 2);
  EXPECT_FALSE(load_json(rot.out / "model" / "model.json")["extra"].contains("rot_dropout"));
  // The rotation net's residual dropout is recorded (training-only: the
  // architecture and the weights' names are the same).
  TrainOptions drop = rot;
  drop.out = test::temp_dir("trainer_grow_drop");
  drop.rot_dropout = 0.2;
  run_training(drop);
  EXPECT_DOUBLE_EQ(load_json(drop.out / "model" / "model.json")["extra"].value("rot_dropout", 0.0), 0.2);
  EXPECT_EQ(SolverModel::load(drop.out / "model").config().rot_depth, cr.rot_depth);
  drop.out = test::temp_dir("trainer_grow_drop_bad");
  drop.rot_dropout = 1.0;
  EXPECT_THROW(run_training(drop), Error);
  // Not silently ignored by the baselines.
  drop.rot_dropout = 0.1;
  drop.arch = "denoiser";
  EXPECT_THROW(run_training(drop), Error);

  TrainOptions pos = rot;
  pos.out = test::temp_dir("trainer_grow_pos");
  pos.stage = "position";
  pos.grow_blocks = 1;
  run_training(pos);
  const SolverConfig cp = SolverModel::load(pos.out / "model").config();
  EXPECT_EQ(cp.depth, c0.depth + 1);
  EXPECT_EQ(cp.rot_depth, c0.rot_depth);
  const NpzArchive wp = read_npz(pos.out / "model" / "model.npz");
  expect_only_trained(wp, "rotation.head.weight", "position.joint_head.weight");
  // scripts/merge-nets.py pairs nets of different depths: the position net
  // (and its depth) of one, the rotation net (and rot_depth) of the other.
  const fs::path merged = test::temp_dir("trainer_grow_merged");
  ASSERT_EQ(run_script("merge-nets.py", {pos.out / "model", rot.out / "model", merged}), 0);
  const SolverModel mm = SolverModel::load(merged);
  EXPECT_EQ(mm.config().depth, c0.depth + 1);
  EXPECT_EQ(mm.config().rot_depth, c0.rot_depth + 2);
  const NpzArchive wm = read_npz(merged / "model.npz");
  EXPECT_EQ(wm.at("position.joint_head.weight").data, wp.at("position.joint_head.weight").data);
  EXPECT_EQ(wm.at("rotation.head.weight").data, wr.at("rotation.head.weight").data);
  // A width change is not a depth change: refused, nothing written.
  TrainOptions other = tiny_options(test::temp_dir("trainer_grow_other"));
  other.width = 8;
  run_training(other);
  const fs::path refused = test::temp_dir("trainer_grow_refused");
  EXPECT_NE(run_script("merge-nets.py", {other.out / "model", rot.out / "model", refused}), 0);
  EXPECT_FALSE(fs::exists(refused / "model.npz"));

  // Resuming the grown run keeps its architecture (it does not grow again).
  pos.resume = true;
  const TrainSummary more = run_training(pos);
  EXPECT_GT(more.steps, 3);
  EXPECT_EQ(SolverModel::load(pos.out / "model").config().depth, c0.depth + 1);
}

TEST(Trainer, LogStateExportResumeAndDeterminism) {
  const fs::path a = test::temp_dir("trainer_a"), b = test::temp_dir("trainer_b");
  const TrainSummary s = run_training(tiny_options(a));
  EXPECT_EQ(s.steps, 6);
  EXPECT_EQ(s.samples, 48);
  EXPECT_EQ(csv_rows(a / "log.csv"), 3);  // header + 2 epochs
  const Json state = load_json(a / "state.json");
  EXPECT_EQ(state["step"], 6);
  EXPECT_TRUE(state["val"].contains("jpe_cm"));
  // The export loads in the Eigen solver; the card says how it was made.
  const SolverModel m = SolverModel::load(a / "model");
  EXPECT_EQ(m.num_markers(), 41);
  EXPECT_EQ(m.num_joints(), 31);
  EXPECT_EQ(m.config().width, 16);
  EXPECT_EQ(model_rest_joints(m).size(), 31u);
  EXPECT_TRUE(m.card().metrics.contains("val"));
  EXPECT_EQ(m.card().extra["steps"], 6);
  EXPECT_EQ(m.card().data["train_shards"], 1);
  EXPECT_EQ(m.card().data["folders"].at(0)["pose_jitter"]["amplitude_deg"], 0.0);

  // Same seed, same data, one thread: the same weights.
  run_training(tiny_options(b));
  const NpzArchive wa = read_npz(a / "model" / "model.npz"), wb = read_npz(b / "model" / "model.npz");
  ASSERT_EQ(wa.size(), wb.size());
  for (const auto& [k, v] : wa) EXPECT_EQ(v.data, wb.at(k).data) << k;

  // Resume: one more epoch continues the step count and appends to the log.
  TrainOptions r = tiny_options(a);
  r.resume = true;
  r.epochs = 1;
  const TrainSummary s2 = run_training(r);
  EXPECT_EQ(s2.steps, 9);
  EXPECT_EQ(csv_rows(a / "log.csv"), 4);
  EXPECT_GE(s2.seconds, s.seconds);

  // The rotation stage from the position weights of an exported model.
  TrainOptions rot = tiny_options(test::temp_dir("trainer_rot"));
  rot.stage = "rotation";
  rot.epochs = 1;
  EXPECT_THROW(run_training(rot), Error);  // needs --init or --resume
  rot.init = a / "model";
  // As if a/model had been assembled by scripts/merge-nets.py: its lineage record keeps that.
  Json card_a = load_json(a / "model" / "model.json");
  card_a["extra"]["merged"] = Json{{"position_net", {{"model", "other-run"}}}};
  save_json(a / "model" / "model.json", card_a);
  const TrainSummary s3 = run_training(rot);
  EXPECT_EQ(s3.steps, 3);
  // The position net stayed frozen.
  const NpzArchive w0 = read_npz(a / "model" / "model.npz"), w1 = read_npz(rot.out / "model" / "model.npz");
  EXPECT_EQ(w0.at("position.joint_head.weight").data, w1.at("position.joint_head.weight").data);
  EXPECT_NE(w0.at("rotation.head.weight").data, w1.at("rotation.head.weight").data);
  // The card says where its weights came from.
  const Json card3 = load_json(rot.out / "model" / "model.json");
  ASSERT_TRUE(card3["extra"].contains("init")) << card3.dump();
  EXPECT_EQ(card3["extra"]["init"]["model"], (a / "model").string());
  EXPECT_EQ(card3["extra"]["init"]["steps"], 9);
  EXPECT_EQ(card3["extra"]["init"]["stage"], "both");
  EXPECT_EQ(card3["extra"]["init"].value("merged", Json()), card_a["extra"]["merged"]);
  EXPECT_FALSE(load_json(a / "model" / "model.json")["extra"].contains("init"));

  // A fresh, deeper rotation net on the same frozen position net.
  TrainOptions fresh = tiny_options(test::temp_dir("trainer_fresh_rot"));
  fresh.stage = "rotation";
  fresh.epochs = 1;
  fresh.fresh_rotation = true;
  fresh.rot_depth = 2;
  EXPECT_THROW(run_training(fresh), Error);  // needs --init
  fresh.init = a / "model";
  run_training(fresh);
  const SolverModel mf = SolverModel::load(fresh.out / "model");
  EXPECT_EQ(mf.config().rot_depth, 2);
  EXPECT_EQ(m.config().rot_depth, 1);
  const NpzArchive w2 = read_npz(fresh.out / "model" / "model.npz");
  EXPECT_EQ(w0.at("position.joint_head.weight").data, w2.at("position.joint_head.weight").data);
  EXPECT_TRUE(w2.count("rotation.blocks.1.qkv.weight"));
  EXPECT_FALSE(w0.count("rotation.blocks.1.qkv.weight"));
  // The same with relative rotation inputs; without --fresh-rotation the
  // init's positions-only rotation net cannot take them.
  TrainOptions rel = fresh;
  rel.out = test::temp_dir("trainer_fresh_rel");
  rel.rotation_relative = true;
  run_training(rel);
  const fs::path rel_out_model = rel.out / "model";
  const SolverModel mr = SolverModel::load(rel_out_model);
  EXPECT_TRUE(mr.config().rotation_relative);
  EXPECT_EQ(mr.config().marker_anchors.size(), 41u);
  const NpzArchive w3 = read_npz(rel.out / "model" / "model.npz");
  EXPECT_EQ(w3.at("rotation.joint_embed_in.weight").shape[1], 6u + 3u * 3u);  // CMU: at most 3 children
  EXPECT_EQ(w0.at("position.joint_head.weight").data, w3.at("position.joint_head.weight").data);
  // And with the joints' markers (the pelvis's waist markers): 4 at most on a
  // cmu41 joint (Head, Hips), so 4 more vectors per joint token.
  TrainOptions jm = fresh;
  jm.out = test::temp_dir("trainer_fresh_jm");
  jm.rotation_joint_markers = true;  // implies the relative inputs
  run_training(jm);
  const SolverConfig cj = SolverModel::load(jm.out / "model").config();
  EXPECT_TRUE(cj.rotation_relative);
  EXPECT_TRUE(cj.rotation_joint_markers);
  EXPECT_EQ(read_npz(jm.out / "model" / "model.npz").at("rotation.joint_embed_in.weight").shape[1],
            6u + 3u * 3u + 3u * 4u);
  // keep_visible_m reaches the written card (the validation solver reads the
  // same config), with a fresh rotation net and with the init's; a run that
  // does not set it keeps the init's value.
  for (const bool fresh_rotation : {true, false}) {
    TrainOptions kv = fresh;
    kv.out = test::temp_dir(fresh_rotation ? "trainer_keep_fresh" : "trainer_keep_init");
    kv.fresh_rotation = fresh_rotation;
    kv.keep_visible_m = 0.05;
    run_training(kv);
    EXPECT_DOUBLE_EQ(SolverModel::load(kv.out / "model").config().keep_visible_m, 0.05) << fresh_rotation;
    TrainOptions again = kv;
    again.out = test::temp_dir(fresh_rotation ? "trainer_keep_fresh2" : "trainer_keep_init2");
    again.init = kv.out / "model";
    again.fresh_rotation = false;
    again.keep_visible_m = -1.0;
    run_training(again);
    EXPECT_DOUBLE_EQ(SolverModel::load(again.out / "model").config().keep_visible_m, 0.05) << fresh_rotation;
  }
  EXPECT_DOUBLE_EQ(SolverModel::load(fresh.out / "model").config().keep_visible_m, 0.0);
  rel.fresh_rotation = false;
  rel.out = test::temp_dir("trainer_fresh_rel2");
  EXPECT_THROW(run_training(rel), Error);
  // A relative rotation net without joint markers cannot take them either.
  TrainOptions jm2 = rel;
  jm2.init = rel_out_model;
  jm2.rotation_joint_markers = true;
  try {
    run_training(jm2);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--rot-joint-markers"), std::string::npos) << e.what();
  }
  fresh.stage = "position";
  EXPECT_THROW(run_training(fresh), Error);  // nothing to make fresh
}

// One-epoch runs of `stage` from `init`, one per seed: what average-nets.py
// averages (same init, different seeds, so different nets).
std::vector<fs::path> one_epoch_runs(const fs::path& init, const std::string& stage, const std::string& name,
                                     std::initializer_list<std::uint64_t> seeds) {
  std::vector<fs::path> runs;
  for (const std::uint64_t seed : seeds) {
    TrainOptions o = tiny_options(test::temp_dir(name + std::to_string(seed)));
    o.stage = stage;
    o.epochs = 1;
    o.init = init;
    o.seed = seed;
    run_training(o);
    runs.push_back(o.out / "model");
  }
  return runs;
}

// `array` of `soup` is the element-wise mean of that of a and b, which differ.
void expect_mean_of_two(const NpzArchive& soup, const NpzArchive& a, const NpzArchive& b, const std::string& array) {
  const std::vector<float> ha = a.at(array).to_floats(), hb = b.at(array).to_floats();
  const std::vector<float> hs = soup.at(array).to_floats();
  ASSERT_EQ(hs.size(), ha.size());
  ASSERT_NE(ha, hb) << array << ": the two runs did not differ";
  for (std::size_t i = 0; i < hs.size(); ++i) EXPECT_FLOAT_EQ(hs[i], 0.5f * (ha[i] + hb[i])) << array << " " << i;
}

// scripts/average-nets.py: the mean of the rotation nets of rotation-stage
// runs from one init; the position net must be the same in all of them.
TEST(Trainer, AverageNetsMeansTheRotationNetsOfOneInit) {
  const fs::path a = test::temp_dir("trainer_avg_init");
  run_training(tiny_options(a));
  auto average_nets = [](const fs::path& out, std::vector<fs::path> models) {
    models.insert(models.begin(), out);
    return run_script("average-nets.py", models);
  };
  const std::vector<fs::path> runs = one_epoch_runs(a / "model", "rotation", "trainer_avg_rot", {11u, 12u});
  const fs::path soup = test::temp_dir("trainer_avg_soup");
  ASSERT_EQ(average_nets(soup, runs), 0);
  const NpzArchive w1 = read_npz(runs[0] / "model.npz"), w2 = read_npz(runs[1] / "model.npz");
  const NpzArchive ws = read_npz(soup / "model.npz");
  ASSERT_EQ(ws.size(), w1.size());
  expect_mean_of_two(ws, w1, w2, "rotation.head.weight");
  EXPECT_EQ(ws.at("rotation.head.weight").dtype, "<f4");
  EXPECT_EQ(ws.at("position.joint_head.weight").data, w1.at("position.joint_head.weight").data);
  // It loads; its card counts both runs' time and awaits eval for metrics.
  const SolverModel m = SolverModel::load(soup);
  EXPECT_EQ(m.num_joints(), 31);
  const Json c1 = load_json(runs[0] / "model.json"), c2 = load_json(runs[1] / "model.json");
  const Json cs = load_json(soup / "model.json");
  EXPECT_DOUBLE_EQ(cs["training_time_s"].get<double>(),
                   c1["training_time_s"].get<double>() + c2["training_time_s"].get<double>());
  EXPECT_EQ(cs["extra"]["averaged"]["models"].size(), 2u);
  EXPECT_TRUE(cs["metrics"].empty());
  EXPECT_EQ(cs["extra"]["init"], c1["extra"]["init"]);

  // Two snapshots of one run (its exports into one --out folder, the later one after
  // a resume, with more time so far) and another run: the first run's time counts
  // once, at its latest snapshot.
  const double t1 = c1["training_time_s"].get<double>(), t2 = c2["training_time_s"].get<double>();
  std::vector<fs::path> snapshots;
  for (const auto& [fraction, command] : {std::pair{0.5, "openmocap train --out run11 --seed 11"},
                                          std::pair{1.0, "openmocap train --out run11 --seed 11 --resume"}}) {
    const fs::path s = test::temp_dir("trainer_avg_snapshot");
    fs::copy(runs[0], s, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    Json card = c1;
    card["command"] = command;
    card["training_time_s"] = fraction * t1;
    save_json(s / "model.json", card);
    snapshots.push_back(s);
  }
  const fs::path soup3 = test::temp_dir("trainer_avg_soup3");
  ASSERT_EQ(average_nets(soup3, {snapshots[0], snapshots[1], runs[1]}), 0);
  const Json c3 = load_json(soup3 / "model.json");
  EXPECT_DOUBLE_EQ(c3["training_time_s"].get<double>(), t1 + t2);
  EXPECT_EQ(c3["extra"]["averaged"]["models"].size(), 3u);

  // The init itself did not start from that init: refused, nothing written.
  const fs::path refused = test::temp_dir("trainer_avg_refused");
  EXPECT_NE(average_nets(refused, {runs[0], a / "model"}), 0);
  EXPECT_FALSE(fs::exists(refused / "model.npz"));
  // One model is not an average.
  EXPECT_NE(average_nets(refused, {runs[0]}), 0);
  // A position net that moved (a position-stage run) is refused too.
  TrainOptions pos = tiny_options(test::temp_dir("trainer_avg_pos"));
  pos.stage = "position";
  pos.epochs = 1;
  pos.init = a / "model";
  run_training(pos);
  EXPECT_NE(average_nets(refused, {runs[0], pos.out / "model"}), 0);
  EXPECT_FALSE(fs::exists(refused / "model.npz"));
}

// --net position: the mean of the position nets of position-stage runs from
// one init; now the rotation nets must be the same.
TEST(Trainer, AverageNetsMeansThePositionNetsWithNetPosition) {
  const fs::path a = test::temp_dir("trainer_avgpos_init");
  run_training(tiny_options(a));
  const std::vector<fs::path> runs = one_epoch_runs(a / "model", "position", "trainer_avgpos_run", {21u, 22u});
  const fs::path soup = test::temp_dir("trainer_avgpos_soup");
  ASSERT_EQ(run_script("average-nets.py", {"--net", "position", soup, runs[0], runs[1]}), 0);
  const NpzArchive w1 = read_npz(runs[0] / "model.npz"), w2 = read_npz(runs[1] / "model.npz");
  const NpzArchive ws = read_npz(soup / "model.npz");
  ASSERT_EQ(ws.size(), w1.size());
  expect_mean_of_two(ws, w1, w2, "position.joint_head.weight");
  EXPECT_EQ(ws.at("rotation.head.weight").data, w1.at("rotation.head.weight").data);
  EXPECT_EQ(SolverModel::load(soup).num_joints(), 31);
  EXPECT_EQ(load_json(soup / "model.json")["extra"]["averaged"]["net"], "position");

  // The default net is the rotation net: these position nets differ, so refused.
  const fs::path refused = test::temp_dir("trainer_avgpos_refused");
  EXPECT_NE(run_script("average-nets.py", {refused, runs[0], runs[1]}), 0);
  // An unknown net is refused too; neither wrote anything.
  EXPECT_NE(run_script("average-nets.py", {"--net", "joint", refused, runs[0], runs[1]}), 0);
  EXPECT_FALSE(fs::exists(refused / "model.npz"));
}

TEST(Trainer, RelativeRotationInputsFromScratch) {
  TrainOptions o = tiny_options(test::temp_dir("trainer_rel_scratch"));
  o.rotation_relative = true;
  o.epochs = 1;
  const TrainSummary s = run_training(o);
  EXPECT_EQ(s.steps, 3);
  const SolverModel m = SolverModel::load(o.out / "model");
  EXPECT_TRUE(m.config().rotation_relative);
  // Resume reads the architecture back from state.json.
  TrainOptions r = o;
  r.resume = true;
  run_training(r);
  EXPECT_TRUE(SolverModel::load(o.out / "model").config().rotation_relative);
}

TEST(Trainer, DataWeightsAreRelativeAndRecordedPerFolder) {
  // One weight for every folder changes nothing (2 is exact in binary, so
  // the sampler draws the very same frames): the weights are relative.
  const fs::path a = test::temp_dir("trainer_w1"), b = test::temp_dir("trainer_w2");
  run_training(tiny_options(a));
  TrainOptions wb = tiny_options(b);
  wb.data_weights = {2.0};
  run_training(wb);
  const NpzArchive na = read_npz(a / "model" / "model.npz"), nb = read_npz(b / "model" / "model.npz");
  for (const auto& [k, v] : na) EXPECT_EQ(v.data, nb.at(k).data) << k;
  EXPECT_EQ(SolverModel::load(b / "model").card().data["folders"].at(0)["sampling_weight"], 2.0);
  EXPECT_EQ(SolverModel::load(a / "model").card().data["folders"].at(0)["sampling_weight"], 1.0);

  // Different weights for two folders draw different frames, and the card
  // says which folder had which.
  const fs::path c = test::temp_dir("trainer_w3");
  TrainOptions wc = tiny_options(c);
  wc.data = {test::tiny_dataset(), test::tiny_dataset()};
  wc.data_weights = {1.0, 5.0};
  run_training(wc);
  const Json folders = SolverModel::load(c / "model").card().data["folders"];
  ASSERT_EQ(folders.size(), 2u);
  EXPECT_EQ(folders.at(0)["sampling_weight"], 1.0);
  EXPECT_EQ(folders.at(1)["sampling_weight"], 5.0);
  const fs::path e = test::temp_dir("trainer_w4");
  TrainOptions we = wc;
  we.out = e;
  we.data_weights = {1.0, 1.0};
  run_training(we);
  const NpzArchive nc = read_npz(c / "model" / "model.npz"), ne = read_npz(e / "model" / "model.npz");
  bool any_differs = false;
  for (const auto& [k, v] : nc) any_differs = any_differs || v.data != ne.at(k).data;
  EXPECT_TRUE(any_differs);
}

TEST(Trainer, BadOptions) {
  TrainOptions o = tiny_options(test::temp_dir("trainer_bad"));
  o.stage = "nonsense";
  EXPECT_THROW(run_training(o), Error);
  o = tiny_options(test::temp_dir("trainer_bad2"));
  o.epochs = 0;
  o.time_budget_min = 0;
  EXPECT_THROW(run_training(o), Error);
  o = tiny_options(test::temp_dir("trainer_bad3"));
  o.data = {test::temp_dir("no_manifest")};
  EXPECT_THROW(run_training(o), Error);
  // --data-weight: one per folder, each finite and > 0.
  for (const std::vector<double>& w : std::vector<std::vector<double>>{{1.0, 2.0}, {0.0}, {-1.0}, {std::nan("")}}) {
    o = tiny_options(test::temp_dir("trainer_bad4"));
    o.data_weights = w;
    EXPECT_THROW(run_training(o), Error);
  }
}

TEST(TakeSolve, LabelMapping) {
  EXPECT_EQ(strip_subject_prefix("Subject:LFHD"), "LFHD");
  EXPECT_EQ(strip_subject_prefix(" a:b:RTOE "), "RTOE");
  EXPECT_EQ(strip_subject_prefix("C7"), "C7");
  const std::vector<std::string> model = {"LFHD", "RFHD", "C7", "T10"};
  const LabelMap m = map_labels({"Bob:rfhd", "Bob:LFHD", "Bob:T10", "Bob:EXTRA"}, model);
  EXPECT_EQ(m.input_of_model, (std::vector<int>{1, 0, -1, 2}));
  EXPECT_EQ(m.missing, (std::vector<std::string>{"C7"}));
  EXPECT_EQ(m.extra, (std::vector<std::string>{"Bob:EXTRA"}));
  EXPECT_EQ(m.matched(), 3);
}

TEST(TakeSolve, TakeFromSequenceMissingAndForeignLayouts) {
  SolverConfig c;
  c.layout = "toy";
  c.marker_names = {"A", "B", "C", "D"};
  MarkerSequence seq;
  seq.labels = {"S:A", "S:B", "S:D", "S:X"};
  seq.frames = 2;
  seq.fps = 100;
  seq.positions.assign(8, Eigen::Vector3f(1, 2, 3));
  seq.visible = {1, 1, 1, 1, 1, 0, 1, 1};
  seq.positions[2] = Eigen::Vector3f(NAN, 0, 0);  // a NaN never reaches the network
  Take t = take_from_sequence(seq, c, "toy.c3d");
  EXPECT_EQ(t.frames, 2);
  EXPECT_EQ(t.visible, (std::vector<std::uint8_t>{1, 1, 0, 0, 1, 0, 0, 1}));
  EXPECT_EQ(t.labels.missing, (std::vector<std::string>{"C"}));
  for (size_t i = 0; i < t.visible.size(); ++i) {
    if (t.visible[i]) {
      EXPECT_TRUE(t.positions[i].allFinite());
    }
  }
  // Too few of the model's markers: an error listing missing and extra labels.
  seq.labels = {"S:P", "S:Q", "S:A", "S:R"};
  try {
    take_from_sequence(seq, c, "foreign.c3d");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("missing B, C, D"), std::string::npos) << w;
    EXPECT_NE(w.find("extra S:P, S:Q, S:R"), std::string::npos) << w;
  }
}

TEST(TakeSolve, SolveShardWritesConsistentBvh) {
  const fs::path out = test::temp_dir("trainer_solve");
  run_training(tiny_options(out));
  const SolverModel m = SolverModel::load(out / "model");
  ShardReader r(tiny_dataset());
  const auto test_idx = r.split("test");
  ASSERT_FALSE(test_idx.empty());
  const fs::path shard = r.dir() / r.entries()[test_idx[0]].file;
  Take take = read_take(shard, m.config());
  EXPECT_EQ(take.frames, 30);
  EXPECT_EQ(take.gt_joints.size(), 30u * 31u);
  // Frame 4 loses every marker: flagged, and the motion repeats frame 3.
  for (int k = 0; k < take.markers; ++k) take.visible[4 * take.markers + k] = 0;
  const TakeSolution s = solve_take(m, take, 7);
  EXPECT_EQ(s.invalid_frames, 1);
  EXPECT_EQ(s.valid[4], 0);
  const Skeleton sk = solved_skeleton(m, s);
  const Motion mo = solved_motion(sk, s);
  EXPECT_EQ(mo.frames, 30);
  for (int j = 0; j < sk.size(); ++j)
    EXPECT_TRUE(mo.rotation(4, j).isApprox(mo.rotation(3, j), 1e-12)) << j;
  // FK of the local rotations reproduces the solved world rotations.
  const Pose p = forward_kinematics(sk, mo, 10);
  for (int j = 0; j < sk.size(); ++j)
    EXPECT_LT(p.rotations[j].angularDistance(s.joint_rotations[10 * 31 + j]), 1e-6) << j;
  EXPECT_TRUE(p.positions[0].isApprox(s.joint_positions[10 * 31], 1e-9));
  // JSON and npz data.
  const Json j = solution_json(m, take, s);
  EXPECT_EQ(j["frames"], 30);
  EXPECT_EQ(j["flagged_frames"], Json::array({4}));
  EXPECT_EQ(j["joints"].size(), 30u);
  EXPECT_TRUE(j.contains("metrics"));
  // The input as it came in: null exactly where the marker was missing.
  ASSERT_EQ(j["input_markers"].size(), 30u);
  for (int f = 0; f < 30; ++f)
    for (int k = 0; k < take.markers; ++k) {
      const size_t i = static_cast<size_t>(f) * take.markers + k;
      const Json& v = j["input_markers"][f][k];
      ASSERT_EQ(v.is_null(), take.visible[i] == 0) << f << " " << k;
      if (!v.is_null()) {
        EXPECT_NEAR(v[0].get<double>(), take.positions[i].x(), 1e-5);
      }
    }
  const NpzArchive z = solution_npz(m, take, s);
  EXPECT_EQ(z.at("J_R").shape, (std::vector<std::size_t>{30, 31, 3, 3}));
  EXPECT_EQ(z.at("M_filled").shape, (std::vector<std::size_t>{30, 41, 3}));
}

}  // namespace
}  // namespace omc
