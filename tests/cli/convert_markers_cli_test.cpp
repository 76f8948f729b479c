// openmocap convert for marker files (C3D -> TRC, TRC -> C3D, C3D -> C3D),
// openmocap info on a TRC file, bad input (exit 1, one line naming the
// file), and the BVH motion conversion beside them.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "openmocap/core/file.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/io/trc.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

test::CommandResult cli(const std::string& args) { return test::run_command(quote(test::cli_path()) + " " + args); }

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n + (!s.empty() && s.back() != '\n');
}

void expect_one_line_error(const test::CommandResult& r, const std::string& name) {
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(count_lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find(name), std::string::npos) << r.output;
}

TEST(CliConvertMarkers, C3dToTrcToC3d) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("convert_markers");
  const fs::path c3d = test::data_path("markers/real/cmu/01_01.c3d");
  auto r = cli("convert " + quote(c3d) + " --out " + quote(dir / "take.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = cli("convert " + quote(dir / "take.trc") + " --out " + quote(dir / "back.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const MarkerSequence a = read_c3d_markers(c3d);
  const MarkerSequence t = read_trc(dir / "take.trc");
  const MarkerSequence b = read_c3d_markers(dir / "back.c3d");
  for (const MarkerSequence* m : {&t, &b}) {
    EXPECT_EQ(m->labels, a.labels);
    EXPECT_EQ(m->frames, a.frames);
    EXPECT_FLOAT_EQ(static_cast<float>(m->fps), static_cast<float>(a.fps));
    EXPECT_EQ(m->visible, a.visible);
    double worst = 0;
    for (std::size_t i = 0; i < a.positions.size(); ++i)
      if (a.visible[i]) worst = std::max(worst, double((m->positions[i] - a.positions[i]).norm()));
    EXPECT_LT(worst, 1e-6);
  }
  // Observed TRC samples must not come back as "filled" (residual 0).
  for (std::size_t i = 0; i < b.residual.size(); ++i)
    if (b.visible[i]) { ASSERT_GT(b.residual[i], 0.0f) << i; }
}

TEST(CliConvertMarkers, TrcUnitsUpAndCut) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("convert_markers");
  const fs::path c3d = test::data_path("markers/real/cmu/01_01.c3d");
  auto r = cli("convert " + quote(c3d) + " --out " + quote(dir / "m.trc") + " --units m --up y --first 100 --frames 20");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string text = read_file(dir / "m.trc");
  EXPECT_NE(text.find("\t20\t"), std::string::npos);
  EXPECT_NE(split_lines(text).at(2).find("\tm\t"), std::string::npos) << split_lines(text).at(2);
  const MarkerSequence a = read_c3d_markers(c3d);
  const MarkerSequence t = read_trc(dir / "m.trc");
  ASSERT_EQ(t.frames, 20);
  const int K = a.marker_count();
  for (int f = 0; f < 20; ++f)
    for (int k = 0; k < K; ++k) {
      ASSERT_EQ(t.is_visible(f, k), a.is_visible(100 + f, k));
      if (!t.is_visible(f, k)) continue;
      const Eigen::Vector3f p = a.at(100 + f, k);
      EXPECT_NEAR(t.at(f, k).y(), p.z(), 1e-5);  // Y up: (x, z, -y)
      EXPECT_NEAR(t.at(f, k).z(), -p.y(), 1e-5);
    }
}

TEST(CliConvertMarkers, C3dRewriteKeepsEverything) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("convert_markers");
  const fs::path src = test::data_path("markers/c3d-format-samples/btk_sample01_Eb015pi.c3d");
  auto r = cli("convert " + quote(src) + " --out " + quote(dir / "re.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const C3dFile a = read_c3d(src), b = read_c3d(dir / "re.c3d");
  EXPECT_TRUE(b.float_storage);
  EXPECT_EQ(b.point_labels, a.point_labels);
  EXPECT_EQ(b.points, a.points);
  EXPECT_EQ(b.residuals, a.residuals);
  EXPECT_EQ(b.analogs, a.analogs);
  EXPECT_EQ(b.events.size(), a.events.size());
  EXPECT_EQ(b.groups.size(), a.groups.size());
  // a cut keeps analogs aligned with the points
  r = cli("convert " + quote(src) + " --out " + quote(dir / "cut.c3d") + " --first 5 --frames 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const C3dFile c = read_c3d(dir / "cut.c3d");
  ASSERT_EQ(c.frames, 10);
  EXPECT_EQ(c.first_frame, a.first_frame + 5);
  EXPECT_EQ(c.point(0, 0), a.point(5, 0));
  if (a.analog_channels > 0) { EXPECT_EQ(c.analog(0, 0), a.analog(5 * a.analog_samples_per_frame, 0)); }
}

TEST(CliConvertMarkers, InfoOnTrc) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("convert_markers");
  ASSERT_EQ(cli("convert " + quote(test::data_path("markers/real/cmu/85_02.c3d")) + " --out " + quote(dir / "t.trc") +
                " --units cm")
                .exit_code,
            0);
  auto r = cli("info " + quote(dir / "t.trc") + " --json " + quote(dir / "t.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const MarkerSequence m = read_c3d_markers(test::data_path("markers/real/cmu/85_02.c3d"));
  const auto j = nlohmann::json::parse(read_file(dir / "t.json"));
  EXPECT_EQ(j["format"], "trc");
  EXPECT_EQ(j["frames"], m.frames);
  EXPECT_EQ(j["marker_count"], m.marker_count());
  EXPECT_DOUBLE_EQ(j["fps"].get<double>(), m.fps);
  EXPECT_EQ(j["units"], "cm");
  EXPECT_NEAR(j["gap_fraction"].get<double>(), m.missing_fraction(), 1e-12);
  // the text summary names the same things
  r = cli("info " + quote(dir / "t.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* key : {"frames", "fps", "marker_count", "units", "gap_fraction"})
    EXPECT_NE(r.output.find(key), std::string::npos) << key << "\n" << r.output;
}

TEST(CliConvertMarkers, BadInput) {
  const fs::path dir = test::temp_dir("convert_markers");
  {
    std::ofstream(dir / "bad.trc") << "PathFileType\t4\t(X/Y/Z)\tbad.trc\nDataRate\tNumFrames\n";
  }
  expect_one_line_error(cli("convert " + quote(dir / "bad.trc") + " --out " + quote(dir / "x.c3d")), "bad.trc");
  expect_one_line_error(cli("info " + quote(dir / "bad.trc")), "bad.trc");
  {
    std::ofstream(dir / "bad.c3d") << "not a c3d file";
  }
  expect_one_line_error(cli("convert " + quote(dir / "bad.c3d") + " --out " + quote(dir / "x.trc")), "bad.c3d");
  expect_one_line_error(cli("convert " + quote(dir / "missing.trc") + " --out " + quote(dir / "x.c3d")), "missing.trc");
  // markers to BVH needs a solve
  std::ofstream(dir / "ok.trc") << "PathFileType\t4\t(X/Y/Z)\tok.trc\n"
                                   "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t1\t1\tmm\n"
                                   "Frame#\tTime\tA\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t1\t2\t3\n";
  expect_one_line_error(cli("convert " + quote(dir / "ok.trc") + " --out " + quote(dir / "x.bvh")), "x.bvh");
  EXPECT_FALSE(fs::exists(dir / "x.c3d"));
  EXPECT_FALSE(fs::exists(dir / "x.trc"));
  // --first past the end
  expect_one_line_error(cli("convert " + quote(dir / "ok.trc") + " --out " + quote(dir / "y.c3d") + " --first 5"),
                        "ok.trc");
  // the good one converts
  auto r = cli("convert " + quote(dir / "ok.trc") + " --out " + quote(dir / "ok.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_c3d_markers(dir / "ok.c3d").frames, 1);
}

TEST(CliConvertMarkers, MotionConversionStillWorks) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("convert_markers");
  const fs::path bvh = test::data_path("motions/cmu-daz/02_01.bvh");
  auto r = cli("convert " + quote(bvh) + " --out " + quote(dir / "o.bvh") + " --frames 10");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_motion(dir / "o.bvh").motion.frames, 10);
  expect_one_line_error(cli("convert " + quote(bvh) + " --out " + quote(dir / "o.trc")), "02_01.bvh");
}

}  // namespace
}  // namespace omc
