// C3D reader: hand-built files (Intel float with a gap, >255 points with
// LABELS2), real takes, gap counts against real-gaps/per_marker.tsv, and
// robustness (truncation and seeded byte flips: omc::Error or success only).
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/c3d.hpp"
#include "test_data.hpp"

namespace {

// --- a tiny Intel C3D writer for the tests ---------------------------------
struct Writer {
  std::string params;  // parameter records after the 4-byte section header
  void raw(const void* p, std::size_t n) { params.append(static_cast<const char*>(p), n); }
  void i16(std::int16_t v) { raw(&v, 2); }
  void f32(float v) { raw(&v, 4); }
  void group(int id, const std::string& name) {
    params += static_cast<char>(name.size());
    params += static_cast<char>(-id);
    params += name;
    i16(3);  // offset: past itself, description length byte, 0 chars
    params += '\0';
  }
  void param(int gid, const std::string& name, int type, std::vector<int> dims, const std::string& data) {
    params += static_cast<char>(name.size());
    params += static_cast<char>(gid);
    params += name;
    const std::size_t len = 2 + 1 + 1 + dims.size() + data.size() + 1;
    i16(static_cast<std::int16_t>(len));
    params += static_cast<char>(type);
    params += static_cast<char>(dims.size());
    for (int d : dims) params += static_cast<char>(d);
    params += data;
    params += '\0';
  }
  // A record whose offset to the next record is `next` whatever its size
  // (for malformed files).
  void param_with_next(int gid, const std::string& name, int type, std::vector<int> dims, const std::string& data,
                       std::int16_t next) {
    params += static_cast<char>(name.size());
    params += static_cast<char>(gid);
    params += name;
    i16(next);
    params += static_cast<char>(type);
    params += static_cast<char>(dims.size());
    for (int d : dims) params += static_cast<char>(d);
    params += data;
    params += '\0';
  }
  static std::string i16s(std::vector<std::int16_t> v) { return std::string(reinterpret_cast<char*>(v.data()), 2 * v.size()); }
  static std::string f32s(std::vector<float> v) { return std::string(reinterpret_cast<char*>(v.data()), 4 * v.size()); }
  static std::string chars(const std::vector<std::string>& v, int width) {
    std::string s;
    for (const auto& x : v) s += x + std::string(width - x.size(), ' ');
    return s;
  }
};

// Intel float file: labels, frames of (x, y, z, w4) per point.
std::string make_c3d(const std::vector<std::string>& labels, const std::vector<std::vector<float>>& frames,
                     float rate = 100.0f) {
  const int P = static_cast<int>(labels.size());
  const int F = static_cast<int>(frames.size());
  Writer w;
  w.group(1, "POINT");
  w.param(1, "USED", 2, {}, Writer::i16s({static_cast<std::int16_t>(P)}));
  w.param(1, "SCALE", 4, {}, Writer::f32s({-0.1f}));
  w.param(1, "RATE", 4, {}, Writer::f32s({rate}));
  w.param(1, "FRAMES", 2, {}, Writer::i16s({static_cast<std::int16_t>(F)}));
  w.param(1, "UNITS", -1, {2}, "mm");
  for (int chunk = 0; chunk * 255 < P; ++chunk) {
    const int n = std::min(255, P - chunk * 255);
    std::vector<std::string> part(labels.begin() + chunk * 255, labels.begin() + chunk * 255 + n);
    w.param(1, chunk == 0 ? "LABELS" : "LABELS" + std::to_string(chunk + 1), -1, {8, n}, Writer::chars(part, 8));
  }
  const std::size_t pblocks = (4 + w.params.size() + 2 + 511) / 512;
  const int data_block = static_cast<int>(2 + pblocks);
  w.param(1, "DATA_START", 2, {}, Writer::i16s({static_cast<std::int16_t>(data_block)}));
  // last record: offset 0
  std::string sec(4, '\0');
  sec[1] = 0x50;
  sec[2] = static_cast<char>(pblocks);
  sec[3] = 84;
  sec += w.params;
  sec += std::string(2, '\0');  // terminator record
  sec.resize(pblocks * 512, '\0');

  std::string h(512, '\0');
  auto put16 = [&](int word, std::uint16_t v) { std::memcpy(&h[2 * (word - 1)], &v, 2); };
  auto putf = [&](int word, float v) { std::memcpy(&h[2 * (word - 1)], &v, 4); };
  h[0] = 2;
  h[1] = 0x50;
  put16(2, static_cast<std::uint16_t>(P));
  put16(3, 0);
  put16(4, 1);
  put16(5, static_cast<std::uint16_t>(F));
  putf(7, -0.1f);
  put16(9, static_cast<std::uint16_t>(data_block));
  putf(11, rate);
  std::string data;
  for (const auto& fr : frames) data += Writer::f32s(fr);
  return h + sec + data;
}

TEST(C3d, HandBuiltIntelFloatWithGap) {
  // 2 points, 3 frames; point B is missing in frame 1 (4th word -1).
  std::vector<std::vector<float>> frames = {
      {10, 20, 30, 2, 100, 200, 300, 0},
      {11, 21, 31, 3, 0, 0, 0, -1},
      {12, 22, 32, 256 + 4, 102, 202, 302, 65535.0f},  // Qualisys-style gap for B
  };
  const std::string bytes = make_c3d({"A", "B"}, frames);
  omc::C3dFile f = omc::parse_c3d(bytes, "hand.c3d");
  EXPECT_EQ(f.point_count, 2);
  EXPECT_EQ(f.frames, 3);
  EXPECT_DOUBLE_EQ(f.point_rate, 100.0);
  EXPECT_EQ(f.point_labels, (std::vector<std::string>{"A", "B"}));
  EXPECT_EQ(f.point_units, "mm");
  EXPECT_TRUE(f.warnings.empty());
  EXPECT_FLOAT_EQ(f.point(1, 0).y(), 21.0f);
  EXPECT_NEAR(f.residual(0, 0), 0.2f, 1e-6);
  EXPECT_FLOAT_EQ(f.residual(0, 1), 0.0f);  // residual 0: visible (gap-filled)
  EXPECT_FLOAT_EQ(f.residual(1, 1), -1.0f);
  EXPECT_FLOAT_EQ(f.residual(2, 1), -1.0f);
  EXPECT_EQ(f.camera_masks[2 * 2 + 0], 1);
  EXPECT_NEAR(f.residual(2, 0), 0.4f, 1e-6);

  omc::MarkerSequence m = omc::to_marker_sequence(f);
  ASSERT_EQ(m.marker_count(), 2);
  EXPECT_EQ(m.frames, 3);
  EXPECT_TRUE(m.is_visible(0, 1));
  EXPECT_FALSE(m.is_visible(1, 1));
  EXPECT_FALSE(m.is_visible(2, 1));
  EXPECT_TRUE(m.at(1, 1).isZero());
  EXPECT_NEAR(m.at(2, 0).z(), 0.032f, 1e-7);
  EXPECT_EQ(m.source_format, "c3d");
}

TEST(C3d, Labels2ForMoreThan255Points) {
  const int P = 300;
  std::vector<std::string> labels;
  std::vector<float> frame;
  for (int i = 0; i < P; ++i) {
    labels.push_back("M" + std::to_string(i));
    frame.insert(frame.end(), {float(i), float(2 * i), float(3 * i), 1});
  }
  omc::C3dFile f = omc::parse_c3d(make_c3d(labels, {frame, frame}), "labels2.c3d");
  ASSERT_EQ(f.point_count, P);
  ASSERT_EQ(f.point_labels.size(), static_cast<std::size_t>(P));
  EXPECT_EQ(f.point_labels[0], "M0");
  EXPECT_EQ(f.point_labels[254], "M254");
  EXPECT_EQ(f.point_labels[255], "M255");
  EXPECT_EQ(f.point_labels[299], "M299");
  EXPECT_NE(f.parameter("POINT", "LABELS2"), nullptr);
  EXPECT_FLOAT_EQ(f.point(1, 299).z(), 897.0f);
}

TEST(C3d, TruncatedDataIsAWarning) {
  std::vector<std::vector<float>> frames(5, std::vector<float>{1, 2, 3, 0});
  std::string bytes = make_c3d({"A"}, frames);
  bytes.resize(bytes.size() - 8);  // frame 5 incomplete
  omc::C3dFile f = omc::parse_c3d(bytes, "short.c3d");
  EXPECT_EQ(f.frames, 4);
  EXPECT_EQ(f.frames_claimed, 5);
  ASSERT_FALSE(f.warnings.empty());
}

TEST(C3d, ErrorsNameFileAndOffset) {
  try {
    omc::parse_c3d(std::string(100, '\0'), "tiny.c3d");
    FAIL() << "expected omc::Error";
  } catch (const omc::Error& e) {
    EXPECT_EQ(e.file(), "tiny.c3d");
    EXPECT_TRUE(e.offset().has_value());
  }
  std::string bytes = make_c3d({"A"}, {{1, 2, 3, 0}});
  bytes[512 + 3] = 99;  // processor type
  try {
    omc::parse_c3d(bytes, "proc.c3d");
    FAIL() << "expected omc::Error";
  } catch (const omc::Error& e) {
    EXPECT_EQ(e.offset(), 515);
    EXPECT_NE(std::string(e.what()).find("processor"), std::string::npos);
  }
}

// Found by fuzz_c3d: a scalar (no dimensions) whose data runs past its
// record's offset has no last dimension to cut; an error, not an abort.
TEST(C3d, ScalarLargerThanItsRecordIsAnError) {
  Writer w;
  w.group(1, "POINT");
  w.param_with_next(1, "RATE", 4, {}, Writer::f32s({100.0f}), 4);
  std::string sec(4, '\0');
  sec[1] = 0x50;
  sec[2] = 1;
  sec[3] = 84;
  sec += w.params;
  sec.resize(512, '\0');
  std::string h(512, '\0');
  h[0] = 2;
  h[1] = 0x50;
  const std::string bytes = h + sec;
  try {
    omc::parse_c3d(bytes, "scalar.c3d");
    FAIL() << "expected omc::Error";
  } catch (const omc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("RATE"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("scalar.c3d"), std::string::npos) << e.what();
  }
}

TEST(C3d, BadParameterSectionRejected) {
  OMC_REQUIRE_DATA();
  try {
    omc::read_c3d(omc::test::data_path("markers/c3d-format-samples/btk_sample18_bad_parameter_section.c3d"));
    FAIL() << "expected omc::Error";
  } catch (const omc::Error& e) {
    EXPECT_EQ(e.offset(), 5771);  // the bogus group record
  }
}

TEST(C3d, EveryWellFormedSampleReads) {
  OMC_REQUIRE_DATA();
  const auto dir = omc::test::data_path("markers/c3d-format-samples");
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    std::string ext = e.path().extension().string();
    for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext != ".c3d") continue;
    const bool bad = name == "btk_others_Empty.c3d" || name == "btk_sample18_bad_parameter_section.c3d";
    if (bad) {
      EXPECT_THROW(omc::read_c3d(e.path()), omc::Error) << name;
    } else {
      EXPECT_NO_THROW(omc::read_c3d(e.path())) << name;
      ++n;
    }
  }
  EXPECT_EQ(n, 43);  // 45 files, two of them broken
}

TEST(C3d, RealTakes) {
  OMC_REQUIRE_DATA();
  {
    const omc::MarkerSequence m = omc::read_c3d_markers(omc::test::data_path("markers/real/cmu/01_01.c3d"));
    EXPECT_EQ(m.marker_count(), 42);
    EXPECT_EQ(m.frames, 2751);
    EXPECT_DOUBLE_EQ(m.fps, 120.0);
    EXPECT_NE(std::find(m.labels.begin(), m.labels.end(), "RBAC-1"), m.labels.end());
  }
  {
    const omc::MarkerSequence m =
        omc::read_c3d_markers(omc::test::data_path("markers/real-gaps/numediart_03_rolling.c3d"));
    EXPECT_EQ(m.marker_count(), 68);
    EXPECT_DOUBLE_EQ(m.fps, 175.0);
    EXPECT_GT(m.missing_fraction(), 0.2);
  }
  for (const char* p : {"markers/real/cmu/85_02.c3d", "markers/real/hdm05/HDM_dg_06-03_03_120.c3d",
                        "markers/real/hdm05/HDM_mm_01-02_03_120.c3d"}) {
    const omc::MarkerSequence m = omc::read_c3d_markers(omc::test::data_path(p));
    EXPECT_GT(m.frames, 0) << p;
    EXPECT_EQ(m.missing_fraction(), 0.0) << p;  // gap-filled takes
    // metres: a human capture volume is a few metres across
    float maxabs = 0;
    for (const auto& v : m.positions) maxabs = std::max(maxabs, v.cwiseAbs().maxCoeff());
    EXPECT_LT(maxabs, 20.0f) << p;
    EXPECT_GT(maxabs, 0.1f) << p;
  }
}

// per_marker.tsv: frames and missing_frames per (take, marker) for C3D takes.
TEST(C3d, MissingCountsMatchPerMarkerTsv) {
  OMC_REQUIRE_DATA();
  std::ifstream in(omc::test::data_path("markers/real-gaps/per_marker.tsv"));
  ASSERT_TRUE(in.good());
  std::string line;
  std::getline(in, line);
  std::map<std::string, omc::MarkerSequence> cache;
  int checked = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) c.push_back(x);
    ASSERT_GE(c.size(), 12u);
    const std::string& file = c[11];
    if (file.size() < 4 || file.substr(file.size() - 4) != ".c3d") continue;
    auto it = cache.find(file);
    if (it == cache.end())
      it = cache.emplace(file, omc::read_c3d_markers(omc::test::data_path("markers/" + file))).first;
    const omc::MarkerSequence& m = it->second;
    const auto k = std::find(m.labels.begin(), m.labels.end(), c[1]) - m.labels.begin();
    ASSERT_LT(k, m.marker_count()) << c[0] << " " << c[1];
    EXPECT_EQ(m.frames, std::stoi(c[2])) << c[0];
    int missing = 0;
    for (int f = 0; f < m.frames; ++f) missing += !m.is_visible(f, static_cast<int>(k));
    EXPECT_EQ(missing, std::stoi(c[3])) << c[0] << " " << c[1];
    ++checked;
  }
  EXPECT_GE(checked, 300);
}

// --- robustness ---------------------------------------------------------------
void expect_error_or_success(const std::string& bytes, const std::string& what) {
  try {
    omc::C3dFile f = omc::parse_c3d(bytes, "mutant.c3d");
    (void)omc::to_marker_sequence(f);
  } catch (const omc::Error&) {
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": non-omc::Error exception: " << e.what();
  }
}

TEST(C3d, TruncationAndByteFlipsNeverCrash) {
  OMC_REQUIRE_DATA();
  std::mt19937 rng(12345);
  for (const char* p : {"markers/c3d-format-samples/btk_sample01_Eb015pi.c3d",
                        "markers/c3d-format-samples/btk_sample02_sgi_real.c3d",
                        "markers/c3d-format-samples/btk_sample02_DEC_INT.C3D",
                        "markers/c3d-format-samples/ezc3d-testFiles_Vicon.c3d"}) {
    const std::string bytes = omc::read_file(omc::test::data_path(p));
    // truncations: every 37 bytes through header + parameters, then coarser
    for (std::size_t n = 0; n < bytes.size(); n += (n < 16384 ? 37 : 4099))
      expect_error_or_success(bytes.substr(0, n), std::string(p) + " cut at " + std::to_string(n));
    // flips, mostly in the header and parameter section
    const std::size_t hot = std::min<std::size_t>(bytes.size(), 16384);
    for (int t = 0; t < 300; ++t) {
      std::string m = bytes;
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int i = 0; i < flips; ++i) {
        const std::size_t at = (t % 4 == 0) ? rng() % m.size() : rng() % hot;
        m[at] = static_cast<char>(rng());
      }
      expect_error_or_success(m, std::string(p) + " flip trial " + std::to_string(t));
    }
  }
}

}  // namespace
