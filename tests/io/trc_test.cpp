// TRC reader and writer: round trip, gaps as empty fields (also NaN and
// all-zero triplets on read), units, the Y-up option, malformed headers and
// rows (errors name the file and the 1-based line), a real take via C3D.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/trc.hpp"
#include "test_data.hpp"

namespace {

omc::MarkerSequence sample() {
  omc::MarkerSequence m;
  m.labels = {"LFHD", "RFHD", "Subj:C7"};
  m.fps = 120;
  m.frames = 5;
  for (int f = 0; f < m.frames; ++f)
    for (int k = 0; k < 3; ++k) {
      m.positions.emplace_back(0.1f * k + 0.0123f * f, -0.4567f + 0.001f * k, 1.5f + 0.01f * f);
      m.visible.push_back(1);
    }
  m.visible[1 * 3 + 2] = 0;  // C7 gap at frame 1
  m.positions[1 * 3 + 2] = Eigen::Vector3f::Zero();
  m.visible[4 * 3 + 0] = 0;  // LFHD gap at the last frame
  m.positions[4 * 3 + 0] = Eigen::Vector3f::Zero();
  return m;
}

// A hand-written OpenSim-layout file (mm) with the given data rows.
std::string trc(const std::string& rows, int frames = 2, const std::string& units = "mm",
                const std::string& labels = "Frame#\tTime\tA\t\t\tB\t\t", int markers = 2) {
  return "PathFileType\t4\t(X/Y/Z)\tt.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
         "100\t100\t" + std::to_string(frames) + "\t" + std::to_string(markers) + "\t" + units + "\t100\t1\t" +
         std::to_string(frames) + "\n" + labels + "\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n" + rows;
}

void expect_error_at(const std::string& text, int line, const std::string& needle) {
  try {
    (void)omc::parse_trc(text, "bad.trc");
    ADD_FAILURE() << "expected omc::Error containing '" << needle << "'";
  } catch (const omc::Error& e) {
    EXPECT_EQ(e.file(), "bad.trc");
    ASSERT_TRUE(e.line().has_value()) << e.what();
    EXPECT_EQ(*e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Trc, RoundTrip) {
  const omc::MarkerSequence m = sample();
  for (const char* units : {"mm", "cm", "m"}) {
    omc::TrcWriteOptions o;
    o.units = units;
    const std::string text = omc::format_trc(m, o);
    const omc::MarkerSequence r = omc::parse_trc(text, "rt.trc");
    EXPECT_EQ(r.source_format, "trc");
    EXPECT_EQ(r.up_axis, "unknown");
    EXPECT_EQ(r.labels, m.labels);
    EXPECT_EQ(r.fps, 120);
    ASSERT_EQ(r.frames, m.frames);
    EXPECT_EQ(r.visible, m.visible) << units;
    EXPECT_TRUE(r.residual.empty());
    for (std::size_t i = 0; i < m.positions.size(); ++i)
      EXPECT_LT((r.positions[i] - m.positions[i]).norm(), 2e-6) << units << " " << i;
  }
}

TEST(Trc, LayoutAndGapsAsEmptyFields) {
  const std::string text = omc::format_trc(sample());
  const auto lines = omc::split_lines(text);
  ASSERT_GE(lines.size(), 11u);
  EXPECT_EQ(lines[0], "PathFileType\t4\t(X/Y/Z)\tmarkers.trc");
  EXPECT_EQ(lines[1], "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames");
  EXPECT_EQ(lines[2], "120\t120\t5\t3\tmm\t120\t1\t5");
  EXPECT_EQ(lines[3], "Frame#\tTime\tLFHD\t\t\tRFHD\t\t\tSubj:C7\t\t");
  EXPECT_EQ(lines[4], "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3");
  EXPECT_EQ(lines[5], "");
  // frame 2 (line 7): C7 missing -> three empty fields at the end
  const std::string row2(lines[7]);
  EXPECT_EQ(row2.substr(0, 2), "2\t");
  EXPECT_EQ(row2.substr(row2.size() - 3), "\t\t\t");
  // frame 5 (line 10): LFHD missing -> empty fields after Frame# and Time
  const std::string row5(lines[10]);
  EXPECT_NE(row5.find("5\t0.033333\t\t\t\t"), std::string::npos) << row5;
}

TEST(Trc, ReadsGapsAsEmptyNanOrZero) {
  const std::string rows =
      "1\t0.00\t\t\t\t1\t2\t3\n"
      "2\t0.01\tNaN\tnan\tNAN\t0\t0\t0\n";
  const omc::MarkerSequence m = omc::parse_trc(trc(rows), "g.trc");
  ASSERT_EQ(m.frames, 2);
  EXPECT_FALSE(m.is_visible(0, 0));
  EXPECT_TRUE(m.is_visible(0, 1));
  EXPECT_FLOAT_EQ(m.at(0, 1).z(), 0.003f);
  EXPECT_FALSE(m.is_visible(1, 0));
  EXPECT_FALSE(m.is_visible(1, 1));
  EXPECT_EQ(m.at(1, 0), Eigen::Vector3f::Zero());
  EXPECT_DOUBLE_EQ(m.missing_fraction(), 0.75);
}

TEST(Trc, Units) {
  const std::string rows = "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n";
  const std::pair<const char*, double> cases[] = {{"mm", 0.001}, {"cm", 0.01}, {"m", 1.0}, {"in", 0.0254}, {"MM", 0.001}};
  for (const auto& [u, s] : cases) {
    const omc::MarkerSequence m = omc::parse_trc(trc(rows, 2, u), "u.trc");
    EXPECT_NEAR(m.at(1, 1).y(), 5 * s, 1e-7) << u;
  }
  expect_error_at(trc(rows, 2, "furlong"), 3, "Units");
}

TEST(Trc, YUpOption) {
  omc::MarkerSequence m = sample();
  omc::TrcWriteOptions o;
  o.y_up = true;
  const omc::MarkerSequence r = omc::parse_trc(omc::format_trc(m, o), "y.trc");
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    if (!m.visible[i]) continue;
    // Z up (x, y, z) -> Y up (x, z, -y): the inverse of the readers' +90 deg about X.
    EXPECT_NEAR(r.positions[i].x(), m.positions[i].x(), 2e-6);
    EXPECT_NEAR(r.positions[i].y(), m.positions[i].z(), 2e-6);
    EXPECT_NEAR(r.positions[i].z(), -m.positions[i].y(), 2e-6);
  }
}

TEST(Trc, AcceptsWhitespaceHeadersCrlfAndTrailingTabs) {
  std::string text = trc("1\t0\t1\t2\t3\t4\t5\t6\t\t\n2\t0.01\t1\t2\t3\t4\t5\t6\n\n\n");
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  const omc::MarkerSequence m = omc::parse_trc(crlf, "crlf.trc");
  EXPECT_EQ(m.frames, 2);
  EXPECT_EQ(m.labels, (std::vector<std::string>{"A", "B"}));
  EXPECT_FLOAT_EQ(m.at(0, 1).x(), 0.004f);
}

TEST(Trc, MalformedHeaders) {
  const std::string ok_rows = "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n";
  expect_error_at("", 1, "empty");
  expect_error_at("Frame#\tTime\n", 1, "PathFileType");
  expect_error_at("PathFileType\t4\t(X/Y/Z)\tt.trc\nDataRate\n", 3, "5 header lines");
  std::string t = trc(ok_rows);
  // DataRate not a number
  std::string bad = t;
  bad.replace(bad.find("\n100\t") + 1, 3, "abc");
  expect_error_at(bad, 3, "DataRate");
  // a missing header key
  bad = t;
  bad.replace(bad.find("NumMarkers"), 10, "Nothing");
  expect_error_at(bad, 2, "NumMarkers");
  // labels: too few, too many, misplaced
  expect_error_at(trc(ok_rows, 2, "mm", "Frame#\tTime\tA\t\t"), 4, "labels but NumMarkers is 2");
  expect_error_at(trc(ok_rows, 2, "mm", "Frame#\tTime\tA\t\t\tB\t\t\tC"), 4, "more labels");
  expect_error_at(trc(ok_rows, 2, "mm", "Frame#\tTime\tA\tB\t\tC"), 4, "every third column");
  expect_error_at(trc(ok_rows, 2, "mm", "Time\tFrame#\tA\t\t\tB"), 4, "Frame#");
}

TEST(Trc, MalformedRows) {
  // too few fields (line 7 is the first data row)
  expect_error_at(trc("1\t0\t1\t2\t3\t4\t5\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), 7, "7 fields (expected 8");
  // too many
  expect_error_at(trc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\t7\n"), 8, "9 fields");
  // non-numeric coordinate, frame, time; infinity
  expect_error_at(trc("1\t0\t1\t2\t3\t4\tx5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), 7, "marker B (Y), column 7");
  expect_error_at(trc("one\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), 7, "frame number");
  expect_error_at(trc("1\t0\t1\t2\t3\t4\t5\t6\n2\tt\t1\t2\t3\t4\t5\t6\n"), 8, "time");
  expect_error_at(trc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\tinf\t2\t3\t4\t5\t6\n"), 8, "not a finite number");
  // a partly empty triplet
  expect_error_at(trc("1\t0\t1\t\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n"), 7, "1 of X, Y, Z empty");
  // NumFrames mismatch: fewer rows (error after the last line), more rows (at the first extra row)
  expect_error_at(trc("1\t0\t1\t2\t3\t4\t5\t6\n", 2), 8, "NumFrames is 2 but the file has 1");
  expect_error_at(trc("1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n3\t0.02\t1\t2\t3\t4\t5\t6\n", 2), 9,
                  "NumFrames is 2 but the file has 3");
}

TEST(Trc, WriteErrors) {
  omc::MarkerSequence m = sample();
  omc::TrcWriteOptions o;
  o.units = "furlong";
  EXPECT_THROW(omc::format_trc(m, o), omc::Error);
  omc::MarkerSequence bad = m;
  bad.labels[0] = "has\ttab";
  EXPECT_THROW(omc::format_trc(bad, {}), omc::Error);
  bad = m;
  bad.positions.pop_back();
  EXPECT_THROW(omc::format_trc(bad, {}), omc::Error);
  bad = m;
  bad.positions[0].x() = NAN;
  EXPECT_THROW(omc::format_trc(bad, {}), omc::Error);
  bad = m;
  bad.fps = 0;
  try {
    omc::write_trc(omc::test::temp_dir("trc") / "z.trc", bad, {});
    FAIL();
  } catch (const omc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("z.trc"), std::string::npos);
  }
}

TEST(Trc, ReadErrorsNameTheFile) {
  try {
    (void)omc::read_trc(omc::test::temp_dir("trc") / "absent.trc");
    FAIL();
  } catch (const omc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("absent.trc"), std::string::npos);
  }
}

TEST(Trc, RealTakeThroughC3d) {
  OMC_REQUIRE_DATA();
  const omc::MarkerSequence c = omc::read_c3d_markers(omc::test::data_path("markers/real/cmu/01_01.c3d"));
  const auto path = omc::test::temp_dir("trc") / "01_01.trc";
  omc::write_trc(path, c, {});
  const omc::MarkerSequence r = omc::read_trc(path);
  EXPECT_EQ(r.labels, c.labels);
  EXPECT_EQ(r.frames, c.frames);
  EXPECT_FLOAT_EQ(static_cast<float>(r.fps), static_cast<float>(c.fps));
  EXPECT_EQ(r.visible, c.visible);
  EXPECT_GT(c.missing_fraction(), 0.0);
  double worst = 0;
  for (std::size_t i = 0; i < c.positions.size(); ++i)
    if (c.visible[i]) worst = std::max(worst, double((r.positions[i] - c.positions[i]).norm()));
  EXPECT_LT(worst, 1e-6);
}

}  // namespace
