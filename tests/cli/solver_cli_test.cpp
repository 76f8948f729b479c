// openmocap train / eval / solve / demo end to end on tiny data (procedural
// bodies, the built-in walk under three take names, 30 frames): a few
// training steps, eval JSON keys, solve writes a BVH that read_bvh loads
// with the model's joints and the take's frames, bad inputs exit 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "openmocap/core/file.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/io/bvh.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }
std::string cli() { return quote(test::cli_path()); }

struct Fixture {
  fs::path root, data, run, model;
  test::CommandResult synth, train;
};

const Fixture& trained() {
  static const Fixture f = [] {
    Fixture x;
    x.root = test::temp_dir("solver_cli");
    // A fixed folder name: motion ids, and so the shards' seeds, are the same in every process.
    const fs::path folder = x.root / "tiny";
    fs::create_directories(folder);
    std::string motions;
    for (const char* n : {"walk_a", "walk_b", "walk_c"}) {
      fs::copy_file(test::source_dir() / "assets" / "motions" / "walk.bvh", folder / (std::string(n) + ".bvh"));
      motions += " " + quote(folder / (std::string(n) + ".bvh"));
    }
    x.data = x.root / "data";
    x.synth = test::run_command(cli() + " synth --motions" + motions + " --out " + quote(x.data) +
                                " --body procedural --max-frames 30 --shapes 1 --seed 2");
    x.run = x.root / "run";
    x.train = test::run_command("OMP_WAIT_POLICY=PASSIVE " + cli() + " train --data " + quote(x.data) + " --out " +
                                quote(x.run) +
                                " --width 16 --depth 1 --rot-depth 1 --heads 2 --batch 8 --epoch-steps 3 "
                                "--epochs 2 --threads 1 --val-frames 10 --no-progress");
    x.model = x.run / "model";
    return x;
  }();
  return f;
}

fs::path test_shard(const Fixture& f) {
  const json m = json::parse(read_file(f.data / "manifest.json"));
  for (const auto& s : m["shards"])
    if (s["split"] == "test") return f.data / s["file"].get<std::string>();
  return {};
}

TEST(CliSolver, TrainWritesLogCheckpointAndModel) {
  const auto& f = trained();
  ASSERT_EQ(f.synth.exit_code, 0) << f.synth.output;
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  EXPECT_NE(f.train.output.find("val JPE"), std::string::npos) << f.train.output;
  EXPECT_TRUE(fs::exists(f.run / "log.csv"));
  EXPECT_TRUE(fs::exists(f.run / "checkpoint_position.pt"));
  EXPECT_TRUE(fs::exists(f.run / "state.json"));
  const json card = json::parse(read_file(f.model / "model.json"));
  for (const char* k : {"architecture", "data", "command", "training_time_s", "metrics"})
    EXPECT_TRUE(card.contains(k)) << k;
  EXPECT_NE(card["command"].get<std::string>().find("train"), std::string::npos);
  EXPECT_EQ(card["extra"]["rest_joints"].size(), 31u);
  const std::string csv = read_file(f.run / "log.csv");
  EXPECT_EQ(csv.rfind("step,epoch,lr,samples,seconds,loss,", 0), 0u) << csv;
}

TEST(CliSolver, TrainReportsItsBlasHeapAndThreads) {
  const auto& f = trained();
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  EXPECT_NE(f.train.output.find(", 1 thread\n"), std::string::npos) << f.train.output;
#ifdef __GLIBC__
  EXPECT_NE(f.train.output.find(", heap tuned,"), std::string::npos) << f.train.output;
#endif
#ifdef OPENMOCAP_EXPECT_OPENBLAS
  // Debian's Ceres brings ATLAS into the process; OpenBLAS must still win.
  EXPECT_NE(f.train.output.find("train: BLAS OpenBLAS ("), std::string::npos) << f.train.output;
#endif
}

TEST(CliSolver, EvalJsonKeysAndBuckets) {
  const auto& f = trained();
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  const fs::path out = f.root / "eval.json";
  auto r = test::run_command(cli() + " eval --model " + quote(f.model) + " --data " + quote(f.data) + " --json " +
                             quote(out) + " --no-progress");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("JPE"), std::string::npos) << r.output;
  const json j = json::parse(read_file(out));
  for (const char* k : {"jpe_cm", "joe_deg", "marker_occluded_cm", "marker_visible_cm", "frames", "buckets"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["split"], "test");
  EXPECT_EQ(j["frames"], 30);
  EXPECT_TRUE(j["jpe_cm"].is_number());
  EXPECT_EQ(j["buckets"]["sequence"].size(), 5u);
  EXPECT_EQ(j["buckets"]["frame"].size(), 5u);
  int seqs = 0;
  for (const auto& b : j["buckets"]["sequence"]) seqs += b["sequences"].get<int>();
  EXPECT_EQ(seqs, 1);
  EXPECT_EQ(j["mirror_average"], false);
  // The same eval with `options`, its JSON.
  auto eval_with = [&](const std::string& options, const std::string& name) {
    const fs::path o = f.root / name;
    auto e = test::run_command(cli() + " eval --model " + quote(f.model) + " --data " + quote(f.data) + " --json " +
                               quote(o) + " --no-progress " + options);
    EXPECT_EQ(e.exit_code, 0) << e.output;
    return json::parse(read_file(o));
  };
  // Test-time mirror averaging: recorded, and a different (averaged) solution.
  const json jm = eval_with("--mirror-average", "eval_mirror.json");
  EXPECT_EQ(jm["mirror_average"], true);
  EXPECT_EQ(jm["frames"], 30);
  EXPECT_NE(jm["jpe_cm"].get<double>(), j["jpe_cm"].get<double>());
  // The rotation net alone on the mirror image: the same positions, other rotations.
  EXPECT_EQ(j["mirror_rotation"], false);  // the card does not ask for it
  const json jr = eval_with("--mirror-rotation on", "eval_mirror_rotation.json");
  EXPECT_EQ(jr["mirror_rotation"], true);
  EXPECT_EQ(jr["jpe_cm"].get<double>(), j["jpe_cm"].get<double>());
  EXPECT_NE(jr["joe_deg"].get<double>(), j["joe_deg"].get<double>());
  r = test::run_command(cli() + " eval --model " + quote(f.model) + " --data " + quote(f.data) +
                        " --no-progress --mirror-rotation sideways");
  EXPECT_NE(r.exit_code, 0) << r.output;
  // Another split; a missing model is an error.
  r = test::run_command(cli() + " eval --model " + quote(f.model) + " --data " + quote(f.data) +
                        " --split val --json - --no-progress");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_command(cli() + " eval --model " + quote(f.root / "nothing") + " --data " + quote(f.data));
  EXPECT_EQ(r.exit_code, 1) << r.output;
}

TEST(CliSolver, SolveShardToBvhAndData) {
  const auto& f = trained();
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  const fs::path shard = test_shard(f);
  ASSERT_FALSE(shard.empty());
  const fs::path bvh = f.root / "solve" / "take.bvh";
  auto r = test::run_command(cli() + " solve " + quote(shard) + " --model " + quote(f.model) + " --out " + quote(bvh));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const MotionFile back = read_bvh(bvh);
  EXPECT_EQ(back.skeleton.size(), 31);
  EXPECT_EQ(back.motion.frames, 30);
  const json j = json::parse(read_file(f.root / "solve" / "take.json"));
  EXPECT_EQ(j["frames"], 30);
  EXPECT_EQ(j["joints"][0].size(), 31u);
  EXPECT_EQ(j["markers"][0].size(), 41u);
  EXPECT_TRUE(j.contains("metrics"));
  EXPECT_EQ(j["model"]["mirror_average"], false);
  r = test::run_command(cli() + " solve " + quote(shard) + " --model " + quote(f.model) + " --out " +
                        quote(f.root / "solve" / "m.bvh") + " --mirror-average");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json jm = json::parse(read_file(f.root / "solve" / "m.json"));
  EXPECT_EQ(jm["model"]["mirror_average"], true);
  EXPECT_NE(jm["joints"][0][0], j["joints"][0][0]);
  EXPECT_EQ(j["model"]["mirror_rotation"], false);
  r = test::run_command(cli() + " solve " + quote(shard) + " --model " + quote(f.model) + " --out " +
                        quote(f.root / "solve" / "r.bvh") + " --mirror-rotation on");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json jr = json::parse(read_file(f.root / "solve" / "r.json"));
  EXPECT_EQ(jr["model"]["mirror_rotation"], true);
  EXPECT_EQ(jr["joints"], j["joints"]);        // the position net ran once, as before
  EXPECT_NE(jr["rotations"], j["rotations"]);  // the rotations are averaged
  // npz data instead of JSON.
  r = test::run_command(cli() + " solve " + quote(shard) + " --model " + quote(f.model) + " --out " +
                        quote(f.root / "solve" / "b.bvh") + " --data-out " + quote(f.root / "solve" / "b.npz"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const NpzArchive z = read_npz(f.root / "solve" / "b.npz");
  EXPECT_EQ(z.at("J_t").shape, (std::vector<std::size_t>{30, 31, 3}));
}

// refine-calibrate on the val split, written into a copy of the model: the
// report's JOE with and without the refinement is what eval then measures on
// the same frames, the fixed joints are those whose local rotation never
// moves in the val shards, and bad input is refused.
TEST(CliSolver, RefineCalibrateWritesACardThatEvalUses) {
  const auto& f = trained();
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  const fs::path model = f.root / "refined_model";
  fs::remove_all(model);
  fs::copy(f.model, model);
  const fs::path rep = f.root / "refine.json";
  auto r = test::run_command(cli() + " refine-calibrate --model " + quote(model) + " --data " + quote(f.data) +
                             " --weights 0 0.3 --min-gain 0 --write-card --no-progress --json " + quote(rep));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("JOE (non-leaf joints)"), std::string::npos) << r.output;
  const json report = json::parse(read_file(rep));
  EXPECT_EQ(report["split"], "val");
  EXPECT_EQ(report["frames"], 30);
  const json card = json::parse(read_file(model / "model.json"));
  EXPECT_EQ(card.value("segment_refine", json()), report["segment_refine"]);
  ASSERT_FALSE(report["segment_refine"]["prior_weights"].empty()) << report.dump();
  EXPECT_LE(report["joe_refined_deg"].get<double>(), report["joe_network_deg"].get<double>());
  for (const auto& j : report["joints"]) {
    double best = j["network_deg"].get<double>();
    for (const auto& w : j["weights"]) best = std::min(best, w["deg"].get<double>());
    EXPECT_NEAR(j["refined_deg"].get<double>(), best, 1e-12) << j.dump();  // min-gain 0: the best one
  }

  auto joe = [&](const std::string& extra) {
    const fs::path out = f.root / "refine_eval.json";
    auto e = test::run_command(cli() + " eval --model " + quote(model) + " --data " + quote(f.data) +
                               " --split val --no-progress --json " + quote(out) + extra);
    EXPECT_EQ(e.exit_code, 0) << e.output;
    const json j = json::parse(read_file(out));
    EXPECT_EQ(j["segment_refine"], extra.empty());
    return j["joe_deg"].get<double>();
  };
  EXPECT_NEAR(joe(""), report["joe_refined_deg"].get<double>(), 1e-9);
  EXPECT_NEAR(joe(" --no-segment-refine"), report["joe_network_deg"].get<double>(), 1e-9);

  // Fixed joints: the local rotation stays within the tolerance in every val frame.
  const json manifest = json::parse(read_file(f.data / "manifest.json"));
  std::vector<double> max_deg(31, 0.0);
  std::vector<std::string> names;
  for (const auto& s : manifest["shards"]) {
    if (s["split"] != "val") continue;
    const NpzArchive z = read_npz(f.data / s["file"].get<std::string>());
    const auto q = z.at("J_local").to_floats();
    for (size_t i = 0; i < q.size() / 4; ++i)
      max_deg[i % 31] = std::max(max_deg[i % 31], 2.0 * std::acos(std::min(1.0, std::abs(double(q[4 * i])))) * 180 / M_PI);
  }
  const auto joint_names = card["architecture"]["joint_names"].get<std::vector<std::string>>();
  const auto fixed = report["fixed_joints"].get<std::vector<std::string>>();
  for (int j = 1; j < 31; ++j) {
    const bool is_fixed = std::find(fixed.begin(), fixed.end(), joint_names[j]) != fixed.end();
    EXPECT_EQ(is_fixed, max_deg[j] <= 0.5) << joint_names[j] << " " << max_deg[j];
  }

  // Calibrated on mirror-averaged rotations: the card then asks for them, and
  // eval (the card's choice by default) measures what the report says.
  const fs::path rep_mr = f.root / "refine_mr.json";
  r = test::run_command(cli() + " refine-calibrate --model " + quote(model) + " --data " + quote(f.data) +
                        " --weights 0 0.3 --min-gain 0 --mirror-rotation on --write-card --no-progress --json " +
                        quote(rep_mr));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json report_mr = json::parse(read_file(rep_mr));
  EXPECT_EQ(report_mr["mirror_rotation"], true);
  EXPECT_EQ(report["mirror_rotation"], false);
  EXPECT_NE(report_mr["joe_network_deg"].get<double>(), report["joe_network_deg"].get<double>());
  EXPECT_EQ(json::parse(read_file(model / "model.json")).value("mirror_rotation", false), true);
  {
    const fs::path out = f.root / "refine_eval_mr.json";
    auto e = test::run_command(cli() + " eval --model " + quote(model) + " --data " + quote(f.data) +
                               " --split val --no-progress --json " + quote(out));
    ASSERT_EQ(e.exit_code, 0) << e.output;
    const json j = json::parse(read_file(out));
    EXPECT_EQ(j["mirror_rotation"], true);
    EXPECT_NEAR(j["joe_deg"].get<double>(), report_mr["joe_refined_deg"].get<double>(), 1e-9);
  }
  r = test::run_command(cli() + " refine-calibrate --model " + quote(model) + " --data " + quote(f.data) +
                        " --mirror-rotation off --write-card --no-progress");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(json::parse(read_file(model / "model.json")).contains("mirror_rotation"));

  r = test::run_command(cli() + " refine-calibrate --model " + quote(model) + " --data " + quote(f.data) +
                        " --split val --weights -1 --no-progress");
  EXPECT_NE(r.exit_code, 0) << r.output;
  r = test::run_command(cli() + " refine-calibrate --model " + quote(f.root / "nothing") + " --data " + quote(f.data));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nothing"), std::string::npos) << r.output;
}

TEST(CliSolver, SolveBadInputsExitOne) {
  const auto& f = trained();
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  const fs::path out = f.root / "bad" / "x.bvh";
  // Missing input file.
  auto r = test::run_command(cli() + " solve " + quote(f.root / "none.npz") + " --model " + quote(f.model) +
                             " --out " + quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  // Unsupported format.
  r = test::run_command(cli() + " solve " + quote(f.data / "manifest.json") + " --model " + quote(f.model) +
                        " --out " + quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  // A layout the model was not trained on: the error lists missing and extra labels.
  {
    NpzArchive z;
    std::vector<float> m(5 * 3 * 3, 0.5f);
    z["M"] = NpyArray::from_floats({5, 3, 3}, m.data());
    z["marker_names"] = NpyArray::from_strings({3}, {"S:FOO", "S:BAR", "S:LFHD"});
    write_npz(f.root / "foreign.npz", z);
  }
  r = test::run_command(cli() + " solve " + quote(f.root / "foreign.npz") + " --model " + quote(f.model) + " --out " +
                        quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("missing"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("S:FOO"), std::string::npos) << r.output;
  // Every frame without a marker: nothing to solve.
  {
    NpzArchive z = read_npz(test_shard(f));
    auto& v = z.at("visible");
    std::fill(v.data.begin(), v.data.end(), '\0');
    write_npz(f.root / "empty.npz", z);
  }
  r = test::run_command(cli() + " solve " + quote(f.root / "empty.npz") + " --model " + quote(f.model) + " --out " +
                        quote(out));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  // Bad training options.
  r = test::run_command(cli() + " train --data " + quote(f.data) + " --out " + quote(f.root / "r2") +
                        " --stage rotation --epochs 1 --no-progress");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  for (const std::string w : {"1 2", "0", "nan"}) {
    r = test::run_command(cli() + " train --data " + quote(f.data) + " --data-weight " + w + " --out " +
                          quote(f.root / "r3") + " --epochs 1 --no-progress");
    EXPECT_EQ(r.exit_code, 1) << w << ": " << r.output;
    EXPECT_NE(r.output.find("--data-weight"), std::string::npos) << w << ": " << r.output;
  }
}

TEST(CliSolver, DemoSolvesWithAModel) {
  const auto& f = trained();
  ASSERT_EQ(f.train.exit_code, 0) << f.train.output;
  const fs::path out = f.root / "demo";
  auto r = test::run_command("OPENMOCAP_DATA=" + quote(f.root / "none") + " " + cli() + " demo --model " +
                             quote(f.model) + " --out " + quote(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("JPE"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("occlusion"), std::string::npos) << r.output;
  for (const char* file : {"demo.bvh", "truth.bvh", "markers.npz", "solved.json"})
    EXPECT_TRUE(fs::exists(out / file)) << file;
  const MotionFile back = read_bvh(out / "demo.bvh");
  EXPECT_EQ(back.skeleton.size(), 31);
  EXPECT_GT(back.motion.frames, 100);
  // Without a model the capture part still runs (exit 0) and says so.
  r = test::run_command(cli() + " demo --model " + quote(f.root / "no-model") + " --out " + quote(f.root / "demo2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("no model"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(f.root / "demo2" / "markers.npz"));
}

}  // namespace
}  // namespace omc
