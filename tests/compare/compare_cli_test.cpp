// `openmocap compare` end to end on tiny data (CI): a dataset from
// `openmocap synth` (three copies of the built-in walk: train / val / test),
// the shipped solver, two learned baselines trained for a few steps, and
// both IK calibrations. Checks the tables, the SVG, the JSON, agreement with
// `openmocap eval` on the same frames, and one clear error for bad input.
#include <gtest/gtest.h>

#include <cmath>

#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "markdown_rows.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/dataset/shard.hpp"
#include "test_data.hpp"
#include "xml_check.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
std::string cli() { return q(test::cli_path()); }
fs::path shipped_model() { return test::source_dir() / "models" / "default"; }

test::CommandResult run(const std::string& args) { return test::run_command(cli() + " " + args); }

/// `openmocap synth` on copies of the built-in walk (one take per split when three).
fs::path synth(const std::string& tag, const std::vector<std::string>& takes, int frames) {
  const fs::path root = test::temp_dir(tag);
  // A fixed folder name: motion ids, and so the shards' seeds, are the same in every process.
  const fs::path folder = root / "tiny";
  fs::create_directories(folder);
  std::string motions;
  for (const auto& t : takes) {
    fs::copy_file(assets_dir() / "motions" / "walk.bvh", folder / (t + ".bvh"));
    motions += " " + q(folder / (t + ".bvh"));
  }
  const auto r = run("synth --motions" + motions + " --out " + q(root / "data") + " --body procedural --max-frames " +
                     std::to_string(frames) + " --shapes 1 --seed 3");
  if (r.exit_code != 0) throw Error("synth failed: " + r.output);
  return root / "data";
}

// Each built once per process (CTest runs every test in its own process).
const fs::path& tiny_data() {
  static const fs::path d = synth("compare_cli_data", {"walk_a", "walk_b", "walk_c"}, 40);
  return d;
}

/// A learned baseline trained for two steps on tiny_data().
fs::path tiny_model(const std::string& arch, const std::string& options) {
  const fs::path out = test::temp_dir("compare_cli_" + arch);
  const auto r = run("train --arch " + arch + " " + options + " --out " + q(out) + " --data " + q(tiny_data()) +
                     " --batch 8 --epoch-steps 2 --epochs 1 --threads 1 --val-frames 10 --seed 1 --no-progress");
  if (r.exit_code != 0) throw Error("train " + arch + " failed: " + r.output);
  return out / "model";
}
const fs::path& denoiser() {
  static const fs::path d = tiny_model("denoiser", "--dense-width 32 --dense-blocks 1");
  return d;
}
const fs::path& neighbour_fill() {
  static const fs::path d = tiny_model("neighbour-fill", "--dense-width 32 --dense-blocks 1 --fill-calib-frames 20");
  return d;
}
const fs::path& no_chain() {
  static const fs::path d = tiny_model("no-chain", "--width 16 --depth 1 --rot-depth 1 --heads 2 --head-hidden 16");
  return d;
}


TEST(CompareCli, EveryMethodEndToEndAgreesWithEval) {
  const fs::path out = test::temp_dir("compare_cli_out");
  const fs::path md = out / "cmp.md";
  const auto r = run("compare --quiet --data " + q(tiny_data()) + " --solvers openmocap=" + q(shipped_model()) +
                     " denoiser=" + q(denoiser()) + " no-chain=" + q(no_chain()) + " --solvers ik-gt,ik-markers neighbour-fill=" + q(neighbour_fill()) + " hybrid --model " +
                     q(shipped_model()) + " --calib-frames 20 --calib-solve-frames 4 --seed 4 --out " + q(md));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<std::string> labels = {"openmocap",  "denoiser",       "no-chain", "ik-gt",
                                           "ik-markers", "neighbour-fill", "hybrid"};

  // Markdown: Table 1 without the ablation, Table 2 = solver + ablation, a row per method in the others.
  const std::string text = read_file(md);
  EXPECT_EQ(test::table_rows_after(text, "**Table 1 analogue**"),
            (std::vector<std::string>{"openmocap", "denoiser", "ik-gt", "ik-markers", "neighbour-fill", "hybrid"}));
  EXPECT_EQ(test::table_rows_after(text, "**Table 2 analogue"), (std::vector<std::string>{"openmocap", "no-chain"}));
  EXPECT_EQ(test::table_rows_after(text, "**Solve speed**"), labels);
  auto fig = test::table_rows_after(text, "**Fig. 8 analogue**");
  ASSERT_FALSE(fig.empty());
  fig.pop_back();  // the frames row
  EXPECT_EQ(fig, labels);
  EXPECT_NE(text.find("compare --quiet --data"), std::string::npos);  // the command line
  EXPECT_NE(text.find("--seed 4"), std::string::npos);
  EXPECT_NE(text.find("(cmp.occlusion.svg)"), std::string::npos);

  // SVG: XML, two panels, one polyline per method in each.
  auto svg = test::XmlReader(read_file(out / "cmp.occlusion.svg")).parse();
  for (const auto& panel : svg->children) {
    if (!panel->attribute("class") || *panel->attribute("class") != "panel") continue;
    std::vector<const test::XmlElement*> lines;
    panel->find_all("polyline", lines);
    ASSERT_EQ(lines.size(), labels.size());
    for (size_t i = 0; i < labels.size(); ++i) EXPECT_EQ(*lines[i]->attribute("data-series"), labels[i]);
  }

  // JSON: finite numbers, the same frames for every method.
  const Json j = load_json(out / "cmp.compare.json");
  ASSERT_EQ(j["methods"].size(), labels.size());
  ASSERT_EQ(j["conditions"].size(), 3u);
  EXPECT_EQ(j["selection"]["shards"].size(), 1u);
  EXPECT_EQ(j["condition_options"]["seed"], 4);
  for (const auto& c : j["conditions"]) {
    const std::string cn = c["name"];
    const std::int64_t scored = c["frames"].get<std::int64_t>() - c["excluded_frames"].get<std::int64_t>();
    EXPECT_EQ(c["frames"], 40);
    EXPECT_GT(scored, 30);
    for (const auto& m : j["methods"]) {
      const Json& mc = m["conditions"][cn];
      for (const char* k : {"jpe_cm", "joe_deg", "marker_occluded_cm", "marker_visible_cm"})
        EXPECT_TRUE(mc[k].is_number() && std::isfinite(mc[k].get<double>())) << m["label"] << " " << cn << " " << k;
      EXPECT_EQ(mc["frames"].get<std::int64_t>(), scored) << m["label"] << " " << cn;
      EXPECT_GT(m["frames_per_second"].get<double>(), 0.0);
    }
  }
  // IK with ground-truth calibration and the hybrid are in the centimetre range, not lost.
  EXPECT_LT(j["methods"][3]["conditions"]["ray+random"]["jpe_cm"].get<double>(), 10.0);
  EXPECT_LT(j["methods"][6]["conditions"]["ray+random"]["jpe_cm"].get<double>(), 10.0);
  EXPECT_GE(j["methods"][6]["info"]["calls"].get<int>(), 3);
  // One shard, three conditions: the ground-truth subjects are calibrated
  // once (ik-gt, neighbour-fill, hybrid), the marker one per condition.
  for (int m : {3, 5, 6}) EXPECT_EQ(j["methods"][m]["info"]["calibrations"], 1) << j["methods"][m]["label"];
  EXPECT_EQ(j["methods"][4]["info"]["calibrations"], 3);

  // The ray condition hides exactly the ray-traced samples.
  const fs::path shard = tiny_data() / j["selection"]["shards"][0]["file"].get<std::string>();
  const Shard s = read_shard(shard);
  double ray = 0;
  for (auto v : s.ray_occluded) ray += v;
  ray /= static_cast<double>(s.ray_occluded.size());
  EXPECT_NEAR(j["conditions"][1]["occluded_fraction"].get<double>(), ray, 1e-12);
  EXPECT_NEAR(j["conditions"][0]["occluded_fraction"].get<double>(), s.occluded_fraction(), 1e-12);

  // The solver's row on the stored input is `openmocap eval`'s on the same frames.
  const auto e = run("eval --no-progress --model " + q(shipped_model()) + " --data " + q(tiny_data()) + " --split test --json " +
                     q(out / "eval.json"));
  ASSERT_EQ(e.exit_code, 0) << e.output;
  const Json ev = load_json(out / "eval.json");
  const Json& mine = j["methods"][0]["conditions"]["ray+random"];
  EXPECT_EQ(mine["frames"], ev["frames"]);
  EXPECT_NEAR(mine["jpe_cm"].get<double>(), ev["jpe_cm"].get<double>(), 1e-6);
  EXPECT_NEAR(mine["joe_deg"].get<double>(), ev["joe_deg"].get<double>(), 1e-6);
  EXPECT_NEAR(mine["marker_occluded_cm"].get<double>(), ev["marker_occluded_cm"].get<double>(), 1e-6);
}

TEST(CompareCli, OutUpdatesItsOwnSectionOfADocument) {
  const fs::path doc = test::temp_dir("compare_cli_doc") / "RESULTS.md";
  write_file_atomic(doc, "# Results\n\nkeep me\n");
  const std::string args = "compare --quiet --data " + q(tiny_data()) + " --solvers openmocap=" + q(shipped_model()) +
                           " --conditions ray --max-frames 20 --out " + q(doc);
  for (int i = 0; i < 2; ++i) ASSERT_EQ(run(args).exit_code, 0);
  const std::string text = read_file(doc);
  EXPECT_EQ(text.rfind("# Results\n\nkeep me\n", 0), 0u);
  EXPECT_EQ(text.find("begin openmocap compare"), text.rfind("begin openmocap compare"));  // once
  EXPECT_NE(text.find("frames [0, 20)"), std::string::npos);
  const Json j = load_json(doc.parent_path() / "RESULTS.compare.json");
  EXPECT_EQ(j["conditions"].size(), 1u);
  EXPECT_EQ(j["methods"][0]["conditions"]["ray"]["frames"].get<int>() +
                j["conditions"][0]["excluded_frames"].get<int>(),
            20);
}

void expect_one_line_error(const test::CommandResult& r, const std::string& what) {
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(r.output.rfind("openmocap: error: ", 0), 0u) << r.output;
  EXPECT_EQ(split_lines(r.output).size(), 1u) << r.output;
  EXPECT_NE(r.output.find(what), std::string::npos) << r.output;
}

TEST(CompareCli, BadInputIsOneClearError) {
  const fs::path out = test::temp_dir("compare_cli_bad");
  const std::string base = "compare --quiet --data " + q(tiny_data()) + " --out " + q(out / "x.md") + " --solvers ";
  expect_one_line_error(run(base + "openmocap=" + q(shipped_model()) + " mosh"), "unknown method 'mosh'");
  expect_one_line_error(run(base + "denoiser=" + q(out / "missing")), (out / "missing").string());
  expect_one_line_error(run(base + "openmocap=" + q(denoiser())), "architecture 'openmocap'");
  const fs::path train_only = synth("compare_cli_train_only", {"walk_a"}, 10);
  expect_one_line_error(run("compare --quiet --data " + q(train_only) + " --out " + q(out / "x.md") + " --solvers ik-gt"),
                        "no shard of split 'test'");
  expect_one_line_error(run("compare --quiet --data " + q(out) + " --out " + q(out / "x.md")), "manifest");
  EXPECT_FALSE(fs::exists(out / "x.md"));
}

}  // namespace
}  // namespace omc
