// openmocap solve on real takes with the shipped model (models/default):
// --out-dir writes every export and prints a QA summary; options for BVH
// axes/units, slices, formats, label maps; SFU takes need an sfu53 model.
// Each run solves a slice (--frames) to keep the suite short; the full takes
// are in docs/FORMATS.md.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "openmocap/core/file.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/c3d.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }
std::string solve() { return quote(test::cli_path()) + " solve "; }

TEST(CliSolveTake, Cmu0101SliceWritesEverything) {
  OMC_REQUIRE_DATA();
  const fs::path in = test::data_path("markers/real/cmu/01_01.c3d"), dir = test::temp_dir("cli_0101");
  const auto r = test::run_command(solve() + quote(in) + " --out-dir " + quote(dir) + " --frames 120");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* s : {"QA:", "residual median", "suspected label swaps", "bone length std", "unknown labels (ignored): RBAC-1",
                        "wrote"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s << "\n" << r.output;
  for (const char* f : {"01_01.bvh", "01_01.json", "01_01_filled.c3d", "01_01.gltf", "01_01_qa.html", "01_01_qa.json"}) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
    EXPECT_NE(r.output.find((dir / f).string()), std::string::npos) << f;
  }
  const json j = json::parse(read_file(dir / "01_01.json"));
  EXPECT_EQ(j["frames"], 120);
  EXPECT_EQ(j["labels"]["unknown"], json::array({"RBAC-1"}));
  EXPECT_EQ(j["up_axis"], "z");
  const MotionFile bvh = read_bvh(dir / "01_01.bvh");
  EXPECT_EQ(bvh.skeleton.size(), 31);
  EXPECT_EQ(bvh.skeleton.name(0), "Hips");
  EXPECT_EQ(bvh.motion.frames, 120);
  const C3dFile orig = read_c3d(in), filled = read_c3d(dir / "01_01_filled.c3d");
  EXPECT_EQ(filled.point_labels, orig.point_labels);
  EXPECT_EQ(filled.frames, 120);
  EXPECT_DOUBLE_EQ(filled.point_rate, 120.0);
  const json qa = json::parse(read_file(dir / "01_01_qa.json"));
  EXPECT_EQ(qa["format"], "openmocap-qa");
  EXPECT_EQ(qa["markers"].size(), 41u);
  for (const char* k : {"gap_percent", "longest_gap_frames", "longest_gap_s", "filled", "filled_ranges", "residual_m", "spikes"})
    EXPECT_TRUE(qa["markers"][0].contains(k)) << k;
  const std::string html = read_file(dir / "01_01_qa.html");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(html.find("<script src"), std::string::npos);
}

TEST(CliSolveTake, Hdm05SliceWithBvhOptionsAndFormats) {
  OMC_REQUIRE_DATA();
  const fs::path in = test::data_path("markers/real/hdm05/HDM_dg_06-03_03_120.c3d"), dir = test::temp_dir("cli_hdm");
  const auto r = test::run_command(solve() + quote(in) + " --out-dir " + quote(dir) +
                                   " --first 50 --frames 60 --bvh-up z --bvh-units m --formats bvh,qa");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("unlabelled points (ignored): *0, *1, *2"), std::string::npos) << r.output;
  const std::string name = "HDM_dg_06-03_03_120";
  EXPECT_TRUE(fs::exists(dir / (name + ".bvh")));
  EXPECT_TRUE(fs::exists(dir / (name + "_qa.json")));
  EXPECT_FALSE(fs::exists(dir / (name + ".json")));
  EXPECT_FALSE(fs::exists(dir / (name + ".gltf")));
  // Z up, metres on disk: read as such, the hips are about a metre up.
  BvhReadOptions ro;
  ro.scale = 1.0;
  ro.y_up = false;
  const MotionFile bvh = read_bvh(dir / (name + ".bvh"), ro);
  EXPECT_EQ(bvh.motion.frames, 60);
  EXPECT_GT(bvh.motion.root_positions[0].z(), 0.6);
  EXPECT_LT(bvh.motion.root_positions[0].z(), 1.3);
  const json qa = json::parse(read_file(dir / (name + "_qa.json")));
  EXPECT_EQ(qa["take"]["frames"], 60);
  EXPECT_EQ(qa["take"]["first_frame"], 50);
}

TEST(CliSolveTake, OldOutFormStillWorksOnC3d) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("cli_out");
  const auto r = test::run_command(solve() + quote(test::data_path("markers/real/cmu/01_01.c3d")) + " --out " +
                                   quote(dir / "a" / "take.bvh") + " --frames 20");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "a" / "take.bvh"));
  EXPECT_TRUE(fs::exists(dir / "a" / "take.json"));
  EXPECT_FALSE(fs::exists(dir / "a" / "take_filled.c3d"));
}

TEST(CliSolveTake, BadInputsExitOneWithOneLine) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("cli_bad");
  const std::string c3d = quote(test::data_path("markers/real/cmu/01_01.c3d"));
  // SFU takes: no sfu53 model is shipped.
  auto r = test::run_command(solve() + quote(test::data_path("markers/real/sfu/0005_Jogging001.txt")) + " --out-dir " +
                             quote(dir / "sfu"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no model for layout sfu53"), std::string::npos) << r.output;
  r = test::run_command(solve() + c3d + " --out-dir " + quote(dir / "x") + " --formats bvh,obj");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("obj"), std::string::npos) << r.output;
  write_file_atomic(dir / "map.json", R"({"layout": "cmu41", "map": {"LFHD": "HEAD"}})");
  r = test::run_command(solve() + c3d + " --out-dir " + quote(dir / "x") + " --label-map " + quote(dir / "map.json"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("HEAD"), std::string::npos) << r.output;
  r = test::run_command(solve() + c3d + " --out-dir " + quote(dir / "x") + " --first 999999");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  r = test::run_command(solve() + c3d);  // neither --out nor --out-dir
  EXPECT_EQ(r.exit_code, 1) << r.output;
  r = test::run_command(solve() + c3d + " --out-dir " + quote(dir / "x") + " --up w");
  EXPECT_NE(r.exit_code, 0) << r.output;
}

}  // namespace
}  // namespace omc
