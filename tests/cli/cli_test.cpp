// End-to-end tests of the openmocap command line.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "openmocap/core/file.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

test::CommandResult info(const fs::path& file, const fs::path& out) {
  return test::run_command(quote(test::cli_path()) + " info " + quote(file) + " --json " + quote(out));
}

// One representative file of each (folder, extension) kind in the shared data.
std::vector<fs::path> one_file_per_kind() {
  std::map<std::string, fs::path> kinds;
  for (auto& e : fs::recursive_directory_iterator(test::data_dir())) {
    if (!e.is_regular_file()) continue;
    std::string name = e.path().filename().string();
    std::string ext = e.path().extension().string();
    if (ext == ".gz") ext = e.path().stem().extension().string() + ext;
    std::string key = e.path().parent_path().string() + "|" + ext;
    if (!kinds.count(key) || name < kinds[key].filename().string()) kinds[key] = e.path();
  }
  std::vector<fs::path> files;
  for (auto& [k, p] : kinds) files.push_back(p);
  return files;
}

TEST(CliInfo, EveryFileKindInSharedData) {
  OMC_REQUIRE_DATA();
  auto dir = test::temp_dir("cli_info");
  std::set<std::string> formats;
  int n = 0;
  for (const auto& file : one_file_per_kind()) {
    if (file.filename() == "btk_others_Empty.c3d") continue;  // the 0-byte file is the error case below
    auto out = dir / ("info" + std::to_string(n++) + ".json");
    auto r = info(file, out);
    ASSERT_EQ(r.exit_code, 0) << file << "\n" << r.output;
    json j = json::parse(read_file(out));
    ASSERT_TRUE(j.contains("format")) << file;
    formats.insert(j["format"].get<std::string>());
    const std::string f = j["format"];
    if (f == "c3d" || f == "sfu" || (f == "npz" && j.contains("frames"))) {
      EXPECT_TRUE(j.contains("frames") && j.contains("fps") && j.contains("markers") && j.contains("missing_fraction"))
          << file << " " << j.dump();
    }
    if (f == "bvh" || f == "asf/amc" || f == "asf") {
      EXPECT_TRUE(j.contains("frames") && j.contains("fps") && j.contains("joints")) << file << " " << j.dump();
    }
  }
  // The kinds the project reads are all recognised.
  for (const char* f : {"bvh", "asf/amc", "asf", "c3d", "sfu", "npz", "obj", "makehuman-target", "mpfb2-rig",
                        "skinning-weights", "tsv"})
    EXPECT_TRUE(formats.count(f)) << "no file was described as " << f;
}

TEST(CliInfo, KnownFactsOfRealTakes) {
  OMC_REQUIRE_DATA();
  auto dir = test::temp_dir("cli_facts");
  auto r = info(test::data_path("markers/real/cmu/01_01.c3d"), dir / "a.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json j = json::parse(read_file(dir / "a.json"));
  EXPECT_EQ(j["frames"], 2751);
  EXPECT_DOUBLE_EQ(j["fps"].get<double>(), 120.0);
  EXPECT_EQ(j["markers"].size(), 42u);
  // real-gaps/README.md: 2773 missing of 115542 samples.
  EXPECT_NEAR(j["missing_fraction"].get<double>(), 2773.0 / 115542.0, 1e-9);

  r = info(test::data_path("motions/cmu-asfamc/01_01.amc"), dir / "b.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  j = json::parse(read_file(dir / "b.json"));
  EXPECT_EQ(j["frames"], 2751);
  EXPECT_EQ(j["joints"].size(), 31u);
  EXPECT_EQ(j["joints"][2], "LeftUpLeg");
}

TEST(CliInfo, BadInputGivesOneClearErrorAndExitOne) {
  auto dir = test::temp_dir("cli_bad");
  write_file_atomic(dir / "bad.bvh", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n");
  auto r = info(dir / "bad.bvh", dir / "o.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad.bvh"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("openmocap: error:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o.json"));

  write_file_atomic(dir / "empty.c3d", "");
  r = info(dir / "empty.c3d", dir / "o.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("empty.c3d"), std::string::npos) << r.output;

  r = info(dir / "does_not_exist.amc", dir / "o.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("not found"), std::string::npos) << r.output;

  write_file_atomic(dir / "x.npz", "PK\x03\x04 this is not a zip");
  r = info(dir / "x.npz", dir / "o.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;

  write_file_atomic(dir / "nan.bvh",
                    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
                    "Xrotation Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: "
                    "0.01\n0 nan 0 0 0 0\n");
  r = info(dir / "nan.bvh", dir / "o.json");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nan.bvh"), std::string::npos) << r.output;
}

TEST(CliInfo, BrokenC3dSamplesNeverCrash) {
  OMC_REQUIRE_DATA();
  auto dir = test::temp_dir("cli_c3d");
  int n = 0;
  for (auto& e : fs::directory_iterator(test::data_path("markers/c3d-format-samples"))) {
    auto ext = e.path().extension().string();
    if (ext != ".c3d" && ext != ".C3D") continue;
    auto r = info(e.path(), dir / ("c" + std::to_string(n++) + ".json"));
    EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1) << e.path() << " exit " << r.exit_code << "\n" << r.output;
    if (r.exit_code == 1) { EXPECT_NE(r.output.find(e.path().filename().string()), std::string::npos) << r.output; }
  }
  EXPECT_GT(n, 40);
}

TEST(CliDemo, RunsOnBuiltInDefaultsWithoutSharedData) {
  auto dir = test::temp_dir("cli_demo");
  // OPENMOCAP_DATA points nowhere: the demo must not need the shared data.
  auto r = test::run_command("OPENMOCAP_DATA=" + quote(dir / "none") + " " + quote(test::cli_path()) +
                             " demo --out " + quote(dir));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("procedural"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cmu41"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "demo.bvh"));
  EXPECT_TRUE(fs::exists(dir / "markers.npz"));
  // The training time printed is the shipped model's whole lineage: its own
  // run plus those of the models it was initialised from (extra.init).
  const json card = json::parse(read_file(test::source_dir() / "models" / "default" / "model.json"));
  double seconds = card["training_time_s"].get<double>();
  for (const json* init = card["extra"].contains("init") ? &card["extra"]["init"] : nullptr; init;
       init = init->contains("init") ? &(*init)["init"] : nullptr)
    seconds += (*init)["training_time_s"].get<double>();
  const std::string trained = "trained " + std::to_string(static_cast<int>(std::lround(seconds / 60.0))) + " min in all";
  EXPECT_NE(r.output.find(trained), std::string::npos) << trained << "\n" << r.output;
  // The written BVH reads back.
  auto back = info(dir / "demo.bvh", dir / "b.json");
  ASSERT_EQ(back.exit_code, 0) << back.output;
  json j = json::parse(read_file(dir / "b.json"));
  EXPECT_GT(j["frames"].get<int>(), 100);
  EXPECT_EQ(j["joints"].size(), 31u);
}

}  // namespace
}  // namespace omc
