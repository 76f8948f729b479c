// openmocap ik end to end on the demo's tiny take (markers.npz with ground
// truth): both calibrations write a BVH with the model's joints and the
// take's frames and report JPE / JOE; bad input exits 1 with one line.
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

struct Demo {
  fs::path dir;
  test::CommandResult run;
};

const Demo& demo() {
  static const Demo d = [] {
    Demo x;
    x.dir = test::temp_dir("ik_cli");
    x.run = test::run_command(cli() + " demo --out " + quote(x.dir));
    return x;
  }();
  return d;
}

TEST(CliIk, SolvesTheDemoTakeWithBothCalibrations) {
  const auto& d = demo();
  ASSERT_EQ(d.run.exit_code, 0) << d.run.output;
  ASSERT_TRUE(fs::exists(d.dir / "markers.npz"));
  for (const char* calib : {"gt", "markers"}) {
    const fs::path bvh = d.dir / (std::string("ik_") + calib + ".bvh"), js = d.dir / (std::string("ik_") + calib + ".json");
    const auto r = test::run_command(cli() + " ik " + quote(d.dir / "markers.npz") + " --calibrate " + calib +
                                     " --calib-frames 60 --frames 40 --out " + quote(bvh) + " --json " + quote(js));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("JPE"), std::string::npos) << r.output;
    const json j = json::parse(read_file(js));
    EXPECT_EQ(j["frames"], 40);
    ASSERT_TRUE(j.contains("metrics"));
    const double jpe = j["metrics"]["jpe_cm"].get<double>();
    EXPECT_TRUE(std::isfinite(jpe));
    EXPECT_GT(jpe, 0.0);
    // Ground-truth calibration on the demo's clean-ish markers: a few cm at most.
    if (std::string(calib) == "gt") { EXPECT_LT(jpe, 5.0); }
    EXPECT_TRUE(j["neighbour_fill"].contains("marker_occluded_cm"));
    const MotionFile m = read_bvh(bvh);
    EXPECT_EQ(m.motion.frames, 40);
    EXPECT_EQ(m.skeleton.size(), static_cast<int>(j["bone_lengths"].size()) + 1);
  }
}

// A take with every marker seen has no occluded-marker error: the JSON says
// null, the summary says nan, and the command still succeeds and writes both
// files (it used to throw on the null after solving, and lose the JSON).
TEST(CliIk, EveryMarkerVisibleStillWritesTheResult) {
  const auto& d = demo();
  ASSERT_EQ(d.run.exit_code, 0) << d.run.output;
  const fs::path tmp = test::temp_dir("ik_cli_all_visible");
  NpzArchive z = read_npz(d.dir / "markers.npz");
  ASSERT_TRUE(z.count("M") && z.count("M1") && z.count("visible"));
  z["M1"] = z.at("M");
  auto& v = z.at("visible");
  std::fill(v.data.begin(), v.data.end(), '\1');
  write_npz(tmp / "all_visible.npz", z);
  const fs::path bvh = tmp / "ik.bvh", js = tmp / "ik.json";
  const auto r = test::run_command(cli() + " ik " + quote(tmp / "all_visible.npz") +
                                   " --calibrate gt --frames 20 --out " + quote(bvh) + " --json " + quote(js));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("occluded nan cm"), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(bvh));
  const json j = json::parse(read_file(js));
  EXPECT_TRUE(j["metrics"]["marker_occluded_cm"].is_null());
  EXPECT_TRUE(j["metrics"]["marker_visible_cm"].is_number());
  EXPECT_EQ(j["neighbour_fill"]["occluded_filled"], 0);
  EXPECT_LT(j["metrics"]["jpe_cm"].get<double>(), 5.0);
}

TEST(CliIk, BadInputExitsOne) {
  const auto& d = demo();
  ASSERT_EQ(d.run.exit_code, 0) << d.run.output;
  const fs::path tmp = test::temp_dir("ik_cli_bad");
  // Missing file.
  auto r = test::run_command(cli() + " ik " + quote(tmp / "nope.npz") + " --out " + quote(tmp / "x.bvh"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("nope.npz"), std::string::npos) << r.output;
  // Truncated npz.
  const std::string bytes = read_file(d.dir / "markers.npz");
  write_file_atomic(tmp / "cut.npz", bytes.substr(0, bytes.size() / 3));
  r = test::run_command(cli() + " ik " + quote(tmp / "cut.npz") + " --out " + quote(tmp / "x.bvh"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cut.npz"), std::string::npos) << r.output;
  // Unknown calibration mode.
  r = test::run_command(cli() + " ik " + quote(d.dir / "markers.npz") + " --calibrate magic --out " +
                        quote(tmp / "x.bvh"));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_FALSE(fs::exists(tmp / "x.bvh"));
}

}  // namespace
}  // namespace omc
