// C3D writer: read -> write -> read is identical for every sample file the
// reader accepts and for the real takes; c3d_with_markers with and without
// an original; frame counts past 65535; integer storage; bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/c3d_writer.hpp"
#include "test_data.hpp"

namespace {

namespace fs = std::filesystem;

std::string upper(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Parameters the writer rewrites to match the data (compared by value).
bool rewritten(const std::string& group, const std::string& name) {
  static const std::set<std::string> k = {"POINT:USED", "POINT:FRAMES", "POINT:SCALE", "POINT:DATA_START",
                                          "POINT:RATE", "ANALOG:USED", "ANALOG:RATE", "TRIAL:ACTUAL_START_FIELD",
                                          "TRIAL:ACTUAL_END_FIELD"};
  return k.count(upper(group) + ":" + upper(name)) > 0;
}

// Identical values (the writer inverts the analog scaling so that the read
// back value is the same float, not just a close one).
bool same_float(float a, float b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// Compares what the reader gives for `a` (the original) and `b` (written and
// read back); returns the first difference, or "" when identical.
std::string compare(const omc::C3dFile& a, const omc::C3dFile& b) {
  auto diff = [](const std::string& what, auto x, auto y) {
    std::ostringstream s;
    s << what << ": " << x << " vs " << y;
    return s.str();
  };
  if (a.frames != b.frames) return diff("frames", a.frames, b.frames);
  if (a.point_count != b.point_count) return diff("points", a.point_count, b.point_count);
  if (a.first_frame != b.first_frame) return diff("first frame", a.first_frame, b.first_frame);
  if (a.point_rate != b.point_rate) return diff("point rate", a.point_rate, b.point_rate);
  if (a.analog_rate != b.analog_rate) return diff("analog rate", a.analog_rate, b.analog_rate);
  if (a.analog_channels != b.analog_channels) return diff("analog channels", a.analog_channels, b.analog_channels);
  if (a.analog_samples_per_frame != b.analog_samples_per_frame)
    return diff("analog samples per frame", a.analog_samples_per_frame, b.analog_samples_per_frame);
  if (a.point_labels != b.point_labels) return "point labels differ";
  if (a.point_descriptions != b.point_descriptions) return "point descriptions differ";
  if (a.point_units != b.point_units) return diff("units", a.point_units, b.point_units);
  if (a.point_types != b.point_types) return "point types differ";
  if (a.analog_labels != b.analog_labels || a.analog_units != b.analog_units ||
      a.analog_descriptions != b.analog_descriptions)
    return "analog labels/units/descriptions differ";
  if (std::fabs(a.point_scale) != std::fabs(b.point_scale) && a.point_scale != 0)
    return diff("|scale|", a.point_scale, b.point_scale);
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    if (a.points[i] != b.points[i]) return diff("point sample " + std::to_string(i), a.points[i].transpose(), b.points[i].transpose());
    if (!same_float(a.residuals[i], b.residuals[i]))
      return diff("residual " + std::to_string(i), a.residuals[i], b.residuals[i]);
    if (a.camera_masks[i] != b.camera_masks[i])
      return diff("camera mask " + std::to_string(i), int(a.camera_masks[i]), int(b.camera_masks[i]));
  }
  if (a.analogs.size() != b.analogs.size()) return diff("analog values", a.analogs.size(), b.analogs.size());
  for (std::size_t i = 0; i < a.analogs.size(); ++i)
    if (!same_float(a.analogs[i], b.analogs[i])) return diff("analog " + std::to_string(i), a.analogs[i], b.analogs[i]);
  if (a.events.size() != b.events.size()) return diff("events", a.events.size(), b.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) {
    const auto &x = a.events[i], &y = b.events[i];
    if (x.label != y.label || x.description != y.description || x.context != y.context || x.display != y.display ||
        static_cast<float>(x.time_s) != static_cast<float>(y.time_s))
      return diff("event " + std::to_string(i), x.label + "@" + std::to_string(x.time_s),
                  y.label + "@" + std::to_string(y.time_s));
  }
  // Every group and parameter is kept as it was, except the layout fields.
  for (const auto& g : a.groups) {
    const omc::C3dGroup* h = b.group(g.name);
    if (!h) return "group " + g.name + " lost";
    if (h->id != g.id || h->description != g.description || h->locked != g.locked) return "group " + g.name + " changed";
    for (const auto& p : g.parameters) {
      const omc::C3dParameter* q = h->find(p.name);
      if (!q) return "parameter " + g.name + ":" + p.name + " lost";
      if (rewritten(g.name, p.name)) continue;
      if (q->type != p.type || q->dims != p.dims || q->raw != p.raw || q->description != p.description ||
          q->locked != p.locked)
        return "parameter " + g.name + ":" + p.name + " changed";
    }
    for (const auto& q : h->parameters)
      if (!g.find(q.name) && !rewritten(g.name, q.name)) return "parameter " + g.name + ":" + q.name + " added";
  }
  for (const auto& h : b.groups)
    if (!a.group(h.name) && upper(h.name) != "POINT" && upper(h.name) != "ANALOG" && upper(h.name) != "TRIAL")
      return "group " + h.name + " added";
  // The rewritten fields hold what was written.
  if (auto* u = b.parameter("POINT", "USED"); !u || u->as_uints().at(0) != static_cast<unsigned>(b.point_count))
    return "POINT:USED does not match";
  if (auto* fr = b.parameter("POINT", "FRAMES"); !fr || fr->as_doubles().at(0) != b.frames) return "POINT:FRAMES does not match";
  if (auto* r = b.parameter("POINT", "RATE"); !r || static_cast<float>(r->as_doubles().at(0)) != static_cast<float>(a.point_rate))
    return "POINT:RATE does not match";
  if (auto* s = b.parameter("POINT", "SCALE"); !s || s->as_doubles().at(0) >= 0) return "POINT:SCALE is not negative";
  if (b.analog_channels > 0)
    if (auto* u = b.parameter("ANALOG", "USED"); !u || u->as_ints().at(0) != b.analog_channels)
      return "ANALOG:USED does not match";
  if (b.frames_claimed != b.frames) return diff("frames claimed", b.frames_claimed, b.frames);
  if (b.processor != omc::C3dProcessor::Intel || !b.float_storage) return "not Intel float";
  if (!b.warnings.empty()) return "the written file reads with a warning: " + b.warnings.front();
  return "";
}

std::string round_trip(const fs::path& path, std::string* written = nullptr) {
  const omc::C3dFile a = omc::read_c3d(path);
  const std::string bytes = omc::format_c3d(a);
  if (bytes.size() % 512 != 0) return "not a whole number of blocks";
  const omc::C3dFile b = omc::parse_c3d(bytes, path.filename().string() + " (written)");
  if (written) *written = bytes;
  return compare(a, b);
}

TEST(C3dWriter, RoundTripEverySampleTheReaderReads) {
  OMC_REQUIRE_DATA();
  const auto dir = omc::test::data_path("markers/c3d-format-samples");
  int checked = 0;
  std::vector<std::string> skipped;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext != ".c3d") continue;
    try {
      (void)omc::read_c3d(e.path());
    } catch (const omc::Error& err) {
      skipped.push_back(e.path().filename().string() + " (" + err.what() + ")");
      continue;
    }
    EXPECT_EQ(round_trip(e.path()), "") << e.path().filename();
    ++checked;
  }
  for (const auto& s : skipped) std::cout << "skipped, the reader rejects it: " << s << "\n";
  EXPECT_GE(checked, 40);
  // The reader's rejections are the two files the BTK suite expects to fail.
  EXPECT_EQ(skipped.size(), 2u);
}

TEST(C3dWriter, RoundTripRealTakes) {
  OMC_REQUIRE_DATA();
  for (const char* rel : {"markers/real/cmu/01_01.c3d", "markers/real/cmu/85_02.c3d",
                          "markers/real/hdm05/HDM_dg_06-03_03_120.c3d", "markers/real/hdm05/HDM_mm_01-02_03_120.c3d"}) {
    EXPECT_EQ(round_trip(omc::test::data_path(rel)), "") << rel;
  }
}

TEST(C3dWriter, IntegerOriginalsKeepResidualBytesAndMasks) {
  OMC_REQUIRE_DATA();
  // An integer DEC file: residual bytes, camera masks and analogs survive the
  // move to Intel float storage.
  const auto path = omc::test::data_path("markers/c3d-format-samples/btk_sample02_DEC_INT.C3D");
  const omc::C3dFile a = omc::read_c3d(path);
  ASSERT_FALSE(a.float_storage);
  const omc::C3dFile b = omc::parse_c3d(omc::format_c3d(a), "dec.c3d");
  EXPECT_EQ(compare(a, b), "");
  int masked = 0;
  for (auto m : b.camera_masks) masked += m != 0;
  EXPECT_GT(masked, 0);
  EXPECT_GT(b.analog_channels, 0);
}

TEST(C3dWriter, IntegerStorageOption) {
  OMC_REQUIRE_DATA();
  const omc::C3dFile a = omc::read_c3d(omc::test::data_path("markers/c3d-format-samples/btk_sample02_pc_int.c3d"));
  ASSERT_FALSE(a.float_storage);
  omc::C3dWriteOptions o;
  o.float_storage = false;
  const omc::C3dFile b = omc::parse_c3d(omc::format_c3d(a, o), "int.c3d");
  EXPECT_FALSE(b.float_storage);
  EXPECT_EQ(b.point_scale, a.point_scale);
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i], b.points[i]) << i;
    EXPECT_EQ(a.residuals[i], b.residuals[i]) << i;
  }
  ASSERT_EQ(a.analogs.size(), b.analogs.size());
  for (std::size_t i = 0; i < a.analogs.size(); ++i) EXPECT_EQ(a.analogs[i], b.analogs[i]) << i;
}

omc::MarkerSequence tiny_sequence(int frames, const std::vector<std::string>& labels) {
  omc::MarkerSequence m;
  m.labels = labels;
  m.fps = 120;
  m.frames = frames;
  const std::size_t K = labels.size();
  m.positions.resize(frames * K);
  m.visible.assign(frames * K, 1);
  for (int f = 0; f < frames; ++f)
    for (std::size_t k = 0; k < K; ++k)
      m.positions[f * K + k] = Eigen::Vector3f(0.1f * k + 0.001f * f, 0.5f, 1.0f + 0.01f * k);
  return m;
}

TEST(C3dWriter, WithoutOriginalBuildsAMinimalC3d) {
  omc::MarkerSequence m = tiny_sequence(4, {"LFHD", "RFHD", "C7"});
  m.source_format = "trc";
  m.visible[1 * 3 + 0] = 0;  // LFHD missing at frame 1
  m.positions[1 * 3 + 0] = Eigen::Vector3f::Zero();
  m.visible[2 * 3 + 1] = 0;  // RFHD gap at frame 2, filled
  std::vector<std::uint8_t> filled(m.positions.size(), 0);
  filled[2 * 3 + 1] = 1;
  const omc::C3dFile c = omc::c3d_with_markers(nullptr, m, filled);
  const omc::C3dFile r = omc::parse_c3d(omc::format_c3d(c), "new.c3d");
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_EQ(r.point_labels, m.labels);
  EXPECT_EQ(r.point_units, "mm");
  EXPECT_EQ(r.point_rate, 120);
  EXPECT_EQ(r.frames, 4);
  EXPECT_EQ(r.analog_channels, 0);
  for (const char* p : {"USED", "SCALE", "RATE", "FRAMES", "DATA_START", "UNITS", "LABELS", "DESCRIPTIONS"})
    EXPECT_NE(r.parameter("POINT", p), nullptr) << p;
  EXPECT_NE(r.parameter("ANALOG", "USED"), nullptr);
  EXPECT_NE(r.parameter("TRIAL", "ACTUAL_START_FIELD"), nullptr);
  EXPECT_EQ(r.parameter("POINT", "DATA_START")->as_ints()[0], r.data_offset / 512 + 1);
  const omc::MarkerSequence back = omc::to_marker_sequence(r);
  ASSERT_EQ(back.frames, 4);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const bool expect_visible = m.visible[i] || filled[i];
    EXPECT_EQ(back.visible[i] != 0, expect_visible) << i;
    if (!expect_visible) {
      EXPECT_EQ(r.residuals[i], -1.0f);
      EXPECT_EQ(r.points[i], Eigen::Vector3f::Zero());
      continue;
    }
    EXPECT_LT((back.positions[i] - m.positions[i]).norm(), 1e-6) << i;
    if (filled[i])
      EXPECT_EQ(back.residual[i], 0.0f) << "filled sample reads back as interpolated";
    else
      EXPECT_GT(back.residual[i], 0.0f) << "observed sample must not read as filled";
  }
}

TEST(C3dWriter, WithOriginalReplacesFoundLabelsAndKeepsTheRest) {
  OMC_REQUIRE_DATA();
  const omc::C3dFile orig = omc::read_c3d(omc::test::data_path("markers/real/cmu/01_01.c3d"));
  omc::MarkerSequence m = omc::to_marker_sequence(orig);
  ASSERT_GT(m.marker_count(), 3);
  const int K = m.marker_count();
  // Marker 0 of the sub-sequence is the original's marker with the most gaps.
  int most = 0, most_gaps = -1;
  for (int k = 0; k < K; ++k) {
    int g = 0;
    for (int f = 0; f < m.frames; ++f) g += !m.is_visible(f, k);
    if (g > most_gaps) most_gaps = g, most = k;
  }
  ASSERT_EQ(orig.point_count, K) << "01_01 holds markers only";
  const int ka = most, kb = most == 0 ? 1 : 0;
  // Keep two markers only (the others must keep their original samples),
  // shift the first by 1 cm and fill its gaps, drop an observed sample of the second.
  omc::MarkerSequence sub;
  sub.labels = {m.labels[ka], m.labels[kb]};
  sub.fps = m.fps;
  sub.frames = m.frames;
  std::vector<std::uint8_t> filled;
  int gaps = 0, dropped_frame = -1;
  for (int f = 0; f < m.frames; ++f) {
    for (int k : {ka, kb}) {
      const std::size_t i = static_cast<std::size_t>(f) * K + k;
      Eigen::Vector3f p = m.positions[i];
      bool vis = m.visible[i] != 0, fill = false;
      if (k == ka) {
        if (!vis) fill = true, p = Eigen::Vector3f(0.2f, 0.3f, 0.4f), ++gaps;
        p += Eigen::Vector3f(0.01f, 0, 0);
      }
      if (k == kb && vis && dropped_frame < 0) dropped_frame = f, vis = false, p = Eigen::Vector3f::Zero();
      sub.positions.push_back(p);
      sub.visible.push_back(vis ? 1 : 0);
      filled.push_back(fill ? 1 : 0);
    }
  }
  ASSERT_GE(dropped_frame, 0);
  ASSERT_GT(gaps, 0) << "01_01 has a marker with gaps to fill";
  const omc::C3dFile c = omc::c3d_with_markers(&orig, sub, filled);
  const omc::C3dFile r = omc::parse_c3d(omc::format_c3d(c), "filled.c3d");
  EXPECT_EQ(r.point_labels, orig.point_labels);
  EXPECT_EQ(r.point_rate, orig.point_rate);
  EXPECT_EQ(r.point_units, orig.point_units);
  EXPECT_EQ(r.analogs, orig.analogs);
  EXPECT_EQ(r.events.size(), orig.events.size());
  const omc::MarkerSequence back = omc::to_marker_sequence(r);
  for (int f = 0; f < m.frames; ++f) {
    const std::size_t o0 = static_cast<std::size_t>(f) * orig.point_count;
    const std::size_t ia = o0 + ka, ib = o0 + kb;
    // marker a: every sample present, shifted; filled ones have residual 0
    ASSERT_TRUE(back.is_visible(f, ka)) << f;
    EXPECT_NEAR(back.at(f, ka).x(), sub.positions[2 * f].x(), 1e-5);
    if (filled[2 * f]) {
      EXPECT_EQ(back.residual[ia], 0.0f);
      EXPECT_EQ(r.camera_masks[ia], 0);
    } else {
      EXPECT_EQ(r.residuals[ia], orig.residuals[ia]) << "observed keeps its residual";
      EXPECT_EQ(r.camera_masks[ia], orig.camera_masks[ia]);
    }
    // marker b: the dropped sample is missing, the others exactly as they were
    if (f == dropped_frame) {
      EXPECT_FALSE(back.is_visible(f, kb));
      EXPECT_EQ(r.residuals[ib], -1.0f);
      EXPECT_EQ(r.points[ib], Eigen::Vector3f::Zero());
    } else {
      EXPECT_EQ(r.points[ib], orig.points[ib]) << f;
      EXPECT_EQ(r.residuals[ib], orig.residuals[ib]) << f;
    }
    // the rest: untouched
    for (int p = 0; p < orig.point_count; ++p) {
      if (p == ka || p == kb) continue;
      EXPECT_EQ(r.points[o0 + p], orig.points[o0 + p]);
      EXPECT_EQ(r.residuals[o0 + p], orig.residuals[o0 + p]);
    }
  }
}

TEST(C3dWriter, MoreThan65535Frames) {
  omc::MarkerSequence m = tiny_sequence(70000, {"A"});
  const omc::C3dFile c = omc::c3d_with_markers(nullptr, m, {});
  const omc::C3dFile r = omc::parse_c3d(omc::format_c3d(c), "long.c3d");
  EXPECT_EQ(r.frames, 70000);
  EXPECT_EQ(r.header.last_frame, 65535);
  EXPECT_EQ(r.point(69999, 0), c.point(69999, 0));
  // Without the TRIAL fields the reader falls back on the float POINT:FRAMES.
  omc::C3dFile no_trial = c;
  no_trial.groups.erase(no_trial.groups.begin() + 2);
  const omc::C3dFile r2 = omc::parse_c3d(omc::format_c3d(no_trial), "long2.c3d");
  EXPECT_EQ(r2.frames, 70000);
  EXPECT_EQ(r2.parameter("POINT", "FRAMES")->type, 4);
}

TEST(C3dWriter, ZeroFrames) {
  omc::MarkerSequence m = tiny_sequence(0, {"A", "B"});
  const omc::C3dFile r = omc::parse_c3d(omc::format_c3d(omc::c3d_with_markers(nullptr, m, {})), "empty.c3d");
  EXPECT_EQ(r.frames, 0);
  EXPECT_EQ(r.point_labels.size(), 2u);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
}

TEST(C3dWriter, ManyLabelsGoToLabels2) {
  std::vector<std::string> labels;
  for (int i = 0; i < 300; ++i) labels.push_back("M" + std::to_string(i));
  const omc::C3dFile r = omc::parse_c3d(omc::format_c3d(omc::c3d_with_markers(nullptr, tiny_sequence(2, labels), {})), "many.c3d");
  EXPECT_EQ(r.point_labels, labels);
  EXPECT_NE(r.parameter("POINT", "LABELS2"), nullptr);
}

TEST(C3dWriter, EventsInTheHeader) {
  omc::C3dFile c = omc::c3d_with_markers(nullptr, tiny_sequence(10, {"A"}), {});
  c.events.push_back({"RHS", "", "", 0.025, true});
  c.events.push_back({"LTO", "", "", 0.05, false});
  const omc::C3dFile r = omc::parse_c3d(omc::format_c3d(c), "ev.c3d");
  ASSERT_EQ(r.events.size(), 2u);
  EXPECT_EQ(r.header.event_count, 2);
  EXPECT_EQ(r.events[0].label, "RHS");
  EXPECT_FLOAT_EQ(static_cast<float>(r.events[1].time_s), 0.05f);
  EXPECT_TRUE(r.events[0].display);
  EXPECT_FALSE(r.events[1].display);
}

TEST(C3dWriter, BadInputIsAnError) {
  omc::MarkerSequence m = tiny_sequence(3, {"A", "B"});
  EXPECT_THROW(omc::c3d_with_markers(nullptr, m, std::vector<std::uint8_t>(5, 0)), omc::Error);
  omc::MarkerSequence bad = m;
  bad.positions.pop_back();
  EXPECT_THROW(omc::c3d_with_markers(nullptr, bad, {}), omc::Error);
  bad = m;
  bad.positions[0].x() = NAN;
  EXPECT_THROW(omc::c3d_with_markers(nullptr, bad, {}), omc::Error);
  bad = m;
  bad.fps = 0;
  EXPECT_THROW(omc::c3d_with_markers(nullptr, bad, {}), omc::Error);
  omc::C3dFromMarkersOptions o;
  o.units = "furlong";
  EXPECT_THROW(omc::c3d_with_markers(nullptr, m, {}, o), omc::Error);
  omc::C3dFile c = omc::c3d_with_markers(nullptr, m, {});
  omc::MarkerSequence longer = tiny_sequence(4, {"A", "B"});
  EXPECT_THROW(omc::c3d_with_markers(&c, longer, {}), omc::Error);
  c.points.pop_back();
  try {
    omc::write_c3d(omc::test::temp_dir("c3dw") / "x.c3d", c);
    FAIL() << "expected omc::Error";
  } catch (const omc::Error& e) {
    EXPECT_NE(std::string(e.what()).find("x.c3d"), std::string::npos) << e.what();
  }
  // Integer storage refuses values that do not fit an int16 at the scale.
  omc::C3dFile big = omc::c3d_with_markers(nullptr, tiny_sequence(2, {"A"}), {});
  big.points[0] = Eigen::Vector3f(1e7f, 0, 0);
  omc::C3dWriteOptions io;
  io.float_storage = false;
  EXPECT_THROW(omc::format_c3d(big, io), omc::Error);
}

TEST(C3dWriter, WriteIsAtomicAndReadable) {
  const fs::path out = omc::test::temp_dir("c3dw") / "take.c3d";
  omc::write_c3d(out, omc::c3d_with_markers(nullptr, tiny_sequence(5, {"A", "B"}), {}));
  const omc::MarkerSequence r = omc::read_c3d_markers(out);
  EXPECT_EQ(r.frames, 5);
  EXPECT_EQ(r.labels, (std::vector<std::string>{"A", "B"}));
}

}  // namespace
