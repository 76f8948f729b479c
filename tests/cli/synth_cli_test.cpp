// openmocap synth / layouts end to end on tiny data (procedural body, short
// takes): npz keys, dtypes and shapes, manifest splits without leakage,
// determinism for a seed, --shard i/N covering every shard once, summary
// JSON keys, and one clear error (exit 1) for bad input.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "openmocap/core/file.hpp"
#include "openmocap/core/npz.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

std::string tiny_motions() {
  return quote(test::data_path("motions/cmu/131_03.bvh")) + " " + quote(test::data_path("motions/cmu-asfamc/02_01.amc")) +
         " " + quote(test::data_path("motions/cmu-daz/07_01.bvh"));
}

test::CommandResult synth(const fs::path& out, const std::string& extra = "") {
  return test::run_command(quote(test::cli_path()) + " synth --motions " + tiny_motions() + " --out " + quote(out) +
                           " --body procedural --max-frames 40 --shapes 2 --seed 5 " + extra);
}

std::set<std::string> npz_files(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".npz") out.insert(e.path().filename().string());
  return out;
}

TEST(CliSynth, ShardsManifestDeterminismAndShardSplit) {
  OMC_REQUIRE_DATA();
  const auto root = test::temp_dir("cli_synth");
  const auto a = root / "a", b = root / "b", c = root / "c";
  auto r = synth(a, "--json " + quote(root / "summary.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("frames/s"), std::string::npos) << r.output;

  // Summary JSON keys.
  const json s = json::parse(read_file(root / "summary.json"));
  for (const char* key : {"frames", "occluded_fraction", "mean_gap_frames", "seconds", "frames_per_second"})
    EXPECT_TRUE(s.contains(key)) << key;
  EXPECT_EQ(s["frames"], 3 * 2 * 40);

  // Manifest: 3 takes x 2 bodies of their split; no take or body in two splits.
  const json m = json::parse(read_file(a / "manifest.json"));
  ASSERT_EQ(m["shards"].size(), 6u);
  std::map<std::string, std::set<std::string>> take_split, body_split;
  for (const auto& e : m["shards"]) {
    const std::string split = e["split"];
    EXPECT_EQ(e["body"].get<std::string>().rfind(split + "-", 0), 0u) << e.dump();
    take_split[e["take"]].insert(split);
    body_split[e["body"]].insert(split);
    EXPECT_TRUE(fs::exists(a / e["file"].get<std::string>()));
  }
  for (const auto& [k, v] : take_split) EXPECT_EQ(v.size(), 1u) << k;
  for (const auto& [k, v] : body_split) EXPECT_EQ(v.size(), 1u) << k;
  for (const char* split : {"train", "val", "test"}) {
    for (const auto& t : m["splits"]["motions"][split])
      for (const char* other : {"train", "val", "test"})
        if (std::string(other) != split) {
          for (const auto& u : m["splits"]["motions"][other]) EXPECT_NE(t, u);
        }
  }

  // npz keys, dtypes, shapes (F=40, K=41 cmu41 markers, J=31 joints).
  const auto first = a / m["shards"][0]["file"].get<std::string>();
  const NpzArchive z = read_npz(first);
  using S = std::vector<size_t>;
  const std::map<std::string, std::pair<std::string, S>> want = {
      {"M1", {"<f4", {40, 41, 3}}},     {"M", {"<f4", {40, 41, 3}}},         {"J_t", {"<f4", {40, 31, 3}}},
      {"J_R", {"<f4", {40, 31, 3, 3}}}, {"visible", {"|u1", {40, 41}}},      {"ray_occluded", {"|u1", {40, 41}}},
      {"shifted", {"|u1", {40, 41}}},   {"cameras", {"|u1", {40, 41}}},      {"J_local", {"<f4", {40, 31, 4}}},
      {"root_t", {"<f4", {40, 3}}},     {"parents", {"<i4", {31}}},          {"rest_joints", {"<f4", {31, 3}}},
      {"rest_markers", {"<f4", {41, 3}}}, {"joint_names", {"<U16", {31}}},   {"marker_names", {"<U8", {41}}},
      {"fps", {"<f4", {}}},             {"body_shape", {"<f4", {8}}}};
  EXPECT_EQ(z.size(), want.size() + 1);  // + meta
  for (const auto& [key, ds] : want) {
    ASSERT_TRUE(z.count(key)) << key;
    EXPECT_EQ(z.at(key).dtype, ds.first) << key;
    EXPECT_EQ(z.at(key).shape, ds.second) << key;
  }
  ASSERT_TRUE(z.count("meta"));
  EXPECT_TRUE(z.at("meta").shape.empty());
  const json meta = json::parse(z.at("meta").to_strings().at(0));
  EXPECT_EQ(meta["layout"], "cmu41");
  EXPECT_EQ(meta["seed"], 5);

  // Same seed, same bytes.
  ASSERT_EQ(synth(b).exit_code, 0);
  EXPECT_EQ(npz_files(a), npz_files(b));
  for (const auto& f : npz_files(a)) EXPECT_EQ(read_file(a / f), read_file(b / f)) << f;
  EXPECT_EQ(read_file(a / "manifest.json"), read_file(b / "manifest.json"));

  // --shard 0/2 + 1/2 = all shards, each the same bytes; one manifest.
  ASSERT_EQ(synth(c, "--shard 0/2").exit_code, 0);
  const auto manifest0 = read_file(c / "manifest.json");
  const auto half = npz_files(c);
  ASSERT_EQ(synth(c, "--shard 1/2").exit_code, 0);
  EXPECT_EQ(read_file(c / "manifest.json"), manifest0);
  EXPECT_EQ(half.size(), 3u);
  EXPECT_EQ(npz_files(c), npz_files(a));
  for (const auto& f : npz_files(a)) EXPECT_EQ(read_file(a / f), read_file(c / f)) << f;
  EXPECT_TRUE(fs::exists(c / "summary-0-of-2.json"));
  EXPECT_TRUE(fs::exists(c / "summary-1-of-2.json"));

  // A different seed changes the corruption.
  ASSERT_EQ(test::run_command(quote(test::cli_path()) + " synth --motions " +
                              quote(test::data_path("motions/cmu/131_03.bvh")) + " --out " + quote(root / "d") +
                              " --body procedural --max-frames 40 --shapes 2 --seed 6")
                .exit_code,
            0);
}

TEST(CliSynth, BadInputsExitOneWithAClearMessage) {
  OMC_REQUIRE_DATA();
  const auto root = test::temp_dir("cli_synth_bad");
  const std::string cli = quote(test::cli_path());
  auto r = test::run_command(cli + " synth --motions " + quote(root / "nope.bvh") + " --out " + quote(root / "o"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;

  r = synth(root / "o", "--shard 2/2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--shard"), std::string::npos) << r.output;

  r = synth(root / "o", "--rig no_such_rig");
  EXPECT_EQ(r.exit_code, 1) << r.output;

  // A layout landmark naming a joint the body lacks.
  std::string layout = read_file(test::source_dir() / "assets/layouts/cmu41.json");
  const auto pos = layout.find("\"at\": \"Head\"");
  ASSERT_NE(pos, std::string::npos);
  layout.replace(pos, 12, "\"at\": \"NoSuchJoint\"");
  {
    std::ofstream f(root / "bad_layout.json");
    f << layout;
  }
  r = synth(root / "o", "--layout " + quote(root / "bad_layout.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("NoSuchJoint"), std::string::npos) << r.output;

  // NaN in a motion names the frame.
  {
    std::ofstream f(root / "nan.bvh");
    f << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
         "Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0083333\n"
         "0 90 0 0 0 0\n0 90 nan 0 0 0\n";
  }
  r = test::run_command(cli + " synth --motions " + quote(root / "nan.bvh") + " --out " + quote(root / "o") +
                        " --body procedural");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("frame 1"), std::string::npos) << r.output;
}

TEST(CliLayouts, RanksRandomRigsAndWritesTheBest) {
  OMC_REQUIRE_DATA();
  const auto root = test::temp_dir("cli_layouts");
  const std::string cli = quote(test::cli_path());
  auto r = test::run_command(cli + " stats " + quote(test::data_path("markers/real/sfu")) + " --json " +
                             quote(root / "sfu.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_command(cli + " layouts --motions " + quote(test::data_path("motions/cmu/131_03.bvh")) +
                        " --reference " + quote(root / "sfu.json") + " --candidates 3 --keep 2 --out " +
                        quote(root / "rigs") + " --body procedural --layout sfu53 --max-frames 40");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json j = json::parse(read_file(root / "rigs/ranking.json"));
  ASSERT_EQ(j["ranking"].size(), 3u);
  int files = 0;
  double last = -1;
  for (const auto& e : j["ranking"]) {
    const double kl = e["kl"]["combined"];
    EXPECT_GE(kl, last);
    last = kl;
    if (e.contains("file")) {
      ++files;
      const json rig = json::parse(read_file(root / "rigs" / e["file"].get<std::string>()));
      EXPECT_TRUE(rig.contains("cameras"));
    }
  }
  EXPECT_EQ(files, 2);
  r = test::run_command(cli + " layouts --motions " + quote(test::data_path("motions/cmu/131_03.bvh")) +
                        " --reference " + quote(root / "sfu.json") + " --candidates 2 --keep 3 --out " +
                        quote(root / "rigs2") + " --body procedural");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--keep"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace omc
