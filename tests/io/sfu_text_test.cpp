// SFU text exports: labels, frames and gap counts against the shared data,
// and malformed lines.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

#include "openmocap/core/error.hpp"
#include "openmocap/io/sfu_text.hpp"
#include "test_data.hpp"

namespace {

std::vector<std::vector<std::string>> read_tsv(const std::filesystem::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) c.push_back(x);
    rows.push_back(c);
  }
  return rows;
}

TEST(SfuText, LabelsFramesAndGapsMatchSharedData) {
  OMC_REQUIRE_DATA();
  const auto markers53 = read_tsv(omc::test::data_path("markers/real/sfu/MARKERS53.tsv"));
  ASSERT_EQ(markers53.size(), 53u);
  std::map<std::string, omc::MarkerSequence> takes;
  for (const char* t : {"0005_Jogging001", "0005_JumpRope001"}) {
    omc::MarkerSequence m = omc::read_sfu_text(omc::test::data_path(std::string("markers/real/sfu/") + t + ".txt"));
    ASSERT_EQ(m.marker_count(), 53) << t;
    for (int k = 0; k < 53; ++k) {
      EXPECT_EQ(m.labels[k], markers53[k][2]) << t;  // label_in_file
      EXPECT_EQ(m.labels[k].substr(m.labels[k].find(':') + 1), markers53[k][1]) << t;
    }
    EXPECT_DOUBLE_EQ(m.fps, 120.0);
    EXPECT_EQ(m.source_format, "sfu");
    takes.emplace(std::string("sfu/") + t, std::move(m));
  }
  int checked = 0;
  for (const auto& r : read_tsv(omc::test::data_path("markers/real-gaps/per_marker.tsv"))) {
    auto it = takes.find(r[0]);
    if (it == takes.end()) continue;
    const omc::MarkerSequence& m = it->second;
    const auto k = std::find(m.labels.begin(), m.labels.end(), r[1]) - m.labels.begin();
    ASSERT_LT(k, 53) << r[1];
    EXPECT_EQ(m.frames, std::stoi(r[2])) << r[0];
    int missing = 0;
    for (int f = 0; f < m.frames; ++f) missing += !m.is_visible(f, static_cast<int>(k));
    EXPECT_EQ(missing, std::stoi(r[3])) << r[0] << " " << r[1];
    ++checked;
  }
  EXPECT_EQ(checked, 106);
  // mm -> m, Y-up -> Z-up: the head marker ARIEL stands about 1.6 m high.
  const omc::MarkerSequence& jog = takes.at("sfu/0005_Jogging001");
  ASSERT_TRUE(jog.is_visible(0, 0));
  EXPECT_NEAR(jog.at(0, 0).z(), 1.623648f, 1e-6);
  EXPECT_NEAR(jog.at(0, 0).x(), 2.639408f, 1e-6);
  EXPECT_NEAR(jog.at(0, 0).y(), 0.070160f, 1e-6);
}

const char* kGood =
    "\n"
    "Frames\tS:A X\tS:A Y\tS:A Z\t\tS:B X\tS:B Y\tS:B Z\t\n"
    "   1\t 1.0\t 2.0\t 3.0\t\t 0.000\t 0.000\t 0.000\t\n"
    "   2\t 1.5\t 2.5\t 3.5\t\t\t\t\t\n"
    "   3\t 1.5\t 2.5\t 3.5\t\t 4\t 5\t 6\t\n";

TEST(SfuText, ParsesSmallExport) {
  omc::MarkerSequence m = omc::parse_sfu_text(kGood, "small.txt", 60.0);
  ASSERT_EQ(m.marker_count(), 2);
  EXPECT_EQ(m.labels[1], "S:B");
  EXPECT_EQ(m.frames, 3);
  EXPECT_DOUBLE_EQ(m.fps, 60.0);
  EXPECT_TRUE(m.is_visible(0, 0));
  EXPECT_FALSE(m.is_visible(0, 1));  // all three exactly zero
  EXPECT_FALSE(m.is_visible(1, 1));  // blank
  EXPECT_TRUE(m.is_visible(2, 1));
  EXPECT_NEAR(m.at(2, 1).x(), 0.004f, 1e-7);
  EXPECT_NEAR(m.at(2, 1).y(), -0.006f, 1e-7);
  EXPECT_NEAR(m.at(2, 1).z(), 0.005f, 1e-7);
}

void expect_line_error(const std::string& text, int line) {
  try {
    omc::parse_sfu_text(text, "bad.txt", 120.0);
    FAIL() << "expected omc::Error for:\n" << text;
  } catch (const omc::Error& e) {
    EXPECT_EQ(e.file(), "bad.txt");
    EXPECT_EQ(e.line(), line) << e.what();
  }
}

TEST(SfuText, MalformedLinesNameTheLine) {
  const std::string head = "\nFrames\tS:A X\tS:A Y\tS:A Z\t\n";
  expect_line_error(head + "1\t1\t2\t3\t\n2\t1\t2\n", 4);          // too few columns
  expect_line_error(head + "1\t1\t2\t3\t\t9\t9\n", 3);             // too many columns
  expect_line_error(head + "1\t1\tabc\t3\t\n", 3);                 // not a number
  expect_line_error(head + "x\t1\t2\t3\t\n", 3);                   // bad frame number
  expect_line_error(head + "1\t1\t2\t3\t\n2\t1\t2\t3e\t\n", 4);    // trailing junk
  expect_line_error("\nFrames\tS:A X\tS:A Q\tS:A Z\t\n", 2);       // bad header
  expect_line_error("\nTime\tS:A X\tS:A Y\tS:A Z\t\n", 2);         // not an SFU header
  EXPECT_THROW(omc::parse_sfu_text("", "empty.txt"), omc::Error);
}

}  // namespace
