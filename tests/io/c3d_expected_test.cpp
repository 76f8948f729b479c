// Checks the C3D reader against markers/c3d-format-samples/EXPECTED.tsv: the
// facts that the BTK and ezc3d test suites assert about the sample files.
// One parameterised test per row; rows whose fact the reader does not model
// (force platforms, rotations, BTK HasParent, ezc3d-internal conventions)
// are skipped with a reason, and C3dExpectedSummary fails if the number of
// checked rows drops below a floor.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/io/c3d.hpp"
#include "test_data.hpp"

namespace {

struct Row {
  int line = 0;
  std::string file, fact, value, tolerance, suite, assertion, own_value, agrees, note;
};

std::vector<std::string> split_tabs(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == '\t') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::filesystem::path samples_dir() { return omc::test::data_path("markers/c3d-format-samples"); }

std::vector<Row> load_rows() {
  std::vector<Row> rows;
  std::ifstream in(samples_dir() / "EXPECTED.tsv");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1 || line.empty()) continue;
    auto f = split_tabs(line);
    f.resize(11);
    rows.push_back({n, f[0], f[1], f[2], f[3], f[4], f[7], f[8], f[9], f[10]});
  }
  if (rows.empty()) rows.push_back({0, "", "no_data", "", "", "", "", "", "", ""});
  return rows;
}

const std::vector<Row>& all_rows() {
  static const std::vector<Row> rows = load_rows();
  return rows;
}

// --- parsed files, cached -------------------------------------------------
struct Parsed {
  std::shared_ptr<omc::C3dFile> file;
  std::string error;        // omc::Error message
  std::string other_error;  // any other exception (a bug)
};

const Parsed& parsed(const std::string& name) {
  static std::map<std::string, Parsed> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  Parsed p;
  try {
    p.file = std::make_shared<omc::C3dFile>(omc::read_c3d(samples_dir() / name));
  } catch (const omc::Error& e) {
    p.error = e.what();
  } catch (const std::exception& e) {
    p.other_error = e.what();
  }
  return cache.emplace(name, std::move(p)).first->second;
}

// --- fact handlers -----------------------------------------------------------
using Value = std::variant<double, std::string>;
using Handler = std::function<Value(const std::smatch&, const omc::C3dFile&, const Row&)>;

struct Rule {
  std::regex pattern;
  Handler handler;
};

int to_i(const std::ssub_match& m) { return std::stoi(m.str()); }

const omc::C3dParameter& need_param(const omc::C3dFile& f, const std::string& g, const std::string& p) {
  const omc::C3dParameter* q = f.parameter(g, p);
  if (!q) throw std::runtime_error("parameter " + g + ":" + p + " not found");
  return *q;
}

template <class T>
const T& at(const std::vector<T>& v, std::size_t i, const char* what) {
  if (i >= v.size()) throw std::runtime_error(std::string("index out of range: ") + what);
  return v[i];
}

std::string point_type_name(omc::C3dPointType t) {
  switch (t) {
    case omc::C3dPointType::Marker: return "btk::Point::Marker";
    case omc::C3dPointType::Angle: return "btk::Point::Angle";
    case omc::C3dPointType::Force: return "btk::Point::Force";
    case omc::C3dPointType::Moment: return "btk::Point::Moment";
    case omc::C3dPointType::Power: return "btk::Point::Power";
    case omc::C3dPointType::Scalar: return "btk::Point::Scalar";
    case omc::C3dPointType::Reaction: return "btk::Point::Reaction";
  }
  return "?";
}

std::string gain_name(int g) {
  switch (g) {
    case 1: return "btk::Analog::PlusMinus10";
    case 2: return "btk::Analog::PlusMinus5";
    case 3: return "btk::Analog::PlusMinus2Dot5";
    case 4: return "btk::Analog::PlusMinus1Dot25";
    case 5: return "btk::Analog::PlusMinus1";
    default: return "btk::Analog::Unknown";
  }
}

std::string type_name(int t) {
  switch (t) {
    case -1: return "ezc3d::CHAR";
    case 1: return "ezc3d::BYTE";
    case 2: return "ezc3d::INT";
    case 4: return "ezc3d::FLOAT";
  }
  return "?";
}

double d(double v) { return v; }

std::string trim_value(std::string v) {
  while (!v.empty() && (v.back() == 'f' || v.back() == ' ')) v.pop_back();
  return v;
}

std::vector<double> display_words(const omc::C3dFile& f) {
  std::vector<double> w;
  for (std::size_t i = 0; i + 1 < f.header.event_display.size(); i += 2)
    w.push_back(f.header.event_display[i] | (f.header.event_display[i + 1] << 8));
  return w;
}

const std::vector<Rule>& rules() {
  static const std::vector<Rule> r = [] {
    std::vector<Rule> v;
    auto add = [&](const char* re, Handler h) { v.push_back({std::regex(re), std::move(h)}); };
    // --- BTK normalised facts
    add(R"(frame_count)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.frames)); });
    add(R"(point_rate_hz)", [](auto&, const omc::C3dFile& f, auto&) { return Value(f.point_rate); });
    add(R"(point_count)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.point_count)); });
    add(R"(analog_rate_hz)", [](auto&, const omc::C3dFile& f, auto&) { return Value(f.analog_rate); });
    add(R"(analog_channel_count)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.analog_channels)); });
    add(R"(analog_sample_count)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.analog_sample_count())); });
    add(R"(max_interpolation_gap)",
        [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.header.max_interpolation_gap)); });
    add(R"(point_scale_abs)", [](auto&, const omc::C3dFile& f, auto&) { return Value(std::fabs(f.point_scale)); });
    add(R"(first_frame)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.first_frame)); });
    add(R"(last_frame)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.last_frame)); });
    add(R"(point\[(\d+)\]\.label)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.point_labels, to_i(m[1]), "point label"));
    });
    add(R"(point\[(\d+)\]\.description)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.point_descriptions, to_i(m[1]), "point description"));
    });
    add(R"(point\[(\d+)\]\.type)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(point_type_name(at(f.point_types, to_i(m[1]), "point type")));
    });
    add(R"(point\[(\d+)\]\.frame\[(\d+)\]\.xyz\[(\d)\])", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      const int p = to_i(m[1]), fr = to_i(m[2]), c = to_i(m[3]);
      if (p >= f.point_count || fr >= f.frames) throw std::runtime_error("point/frame out of range");
      return Value(d(f.point(fr, p)[c]));
    });
    add(R"(point\[(\d+)\]\.frame\[(\d+)\]\.residual)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      const int p = to_i(m[1]), fr = to_i(m[2]);
      if (p >= f.point_count || fr >= f.frames) throw std::runtime_error("point/frame out of range");
      return Value(d(f.residual(fr, p)));
    });
    add(R"(analog\[(\d+)\]\.label)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.analog_labels, to_i(m[1]), "analog label"));
    });
    add(R"(analog\[(\d+)\]\.description)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.analog_descriptions, to_i(m[1]), "analog description"));
    });
    add(R"(analog\[(\d+)\]\.gain)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(gain_name(at(f.analog_gains, to_i(m[1]), "analog gain")));
    });
    add(R"(analog\[(\d+)\]\.sample\[(\d+)\])", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      const int c = to_i(m[1]), s = to_i(m[2]);
      if (c >= f.analog_channels || s >= f.analog_sample_count()) throw std::runtime_error("analog out of range");
      return Value(d(f.analog(s, c)));
    });
    add(R"(event_count)", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.events.size())); });
    add(R"(event\[(\d+)\]\.label)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.events, to_i(m[1]), "event").label);
    });
    add(R"(event\[(\d+)\]\.description)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.events, to_i(m[1]), "event").description);
    });
    add(R"(event\[(\d+)\]\.time_s)", [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(at(f.events, to_i(m[1]), "event").time_s);
    });
    // BTK parameterOverflow: the ANALYSIS group and its VALUES parameter exist.
    add(R"(assert)", [](auto&, const omc::C3dFile& f, const Row& row) {
      const bool want_values = row.assertion.find("VALUES") != std::string::npos;
      const omc::C3dGroup* g = f.group("ANALYSIS");
      const bool ok = g && (!want_values || g->find("VALUES"));
      return Value(ok ? "true" : "false");
    });
    // --- ezc3d header()
    auto hdr = [&](const char* name, std::function<double(const omc::C3dFile&)> fn) {
      add((std::string(R"(c3d\.header\(\)\.)") + name + R"(\(\))").c_str(),
          [fn](auto&, const omc::C3dFile& f, auto&) { return Value(fn(f)); });
    };
    hdr("checksum", [](auto& f) { return d(f.header.key); });
    hdr("keyLabelPresent", [](auto& f) { return d(f.header.label_range_key); });
    hdr("firstBlockKeyLabel", [](auto& f) { return d(f.header.label_range_block); });
    hdr("fourCharPresent", [](auto& f) { return d(f.header.four_char_events_key); });
    hdr("nb3dPoints", [](auto& f) { return d(f.header.point_count); });
    hdr("nbMaxInterpGap", [](auto& f) { return d(f.header.max_interpolation_gap); });
    hdr("scaleFactor", [](auto& f) { return d(f.header.scale); });
    hdr("frameRate", [](auto& f) { return d(f.header.frame_rate); });
    hdr("nbAnalogsMeasurement", [](auto& f) { return d(f.header.analog_values_per_frame); });
    hdr("nbAnalogByFrame", [](auto& f) { return d(f.analog_channels > 0 ? f.analog_samples_per_frame : 0); });
    hdr("nbAnalogs", [](auto& f) { return d(f.analog_channels); });
    hdr("nbEvents", [](auto& f) { return d(f.header.event_count); });
    hdr(R"(eventsTime\(\)\.size)", [](auto& f) { return d(f.header.event_times.size()); });  // .size()
    hdr(R"(eventsLabel\(\)\.size)", [](auto& f) { return d(f.header.event_labels.size()); });
    // ezc3d frames are 0-based and count what was read (Optotrak is truncated).
    hdr("firstFrame", [](auto& f) { return d(f.first_frame - 1); });
    hdr("lastFrame", [](auto& f) { return d(f.first_frame - 1 + f.frames - 1); });
    hdr("nbFrames", [](auto& f) { return d(f.frames); });
    // In-loop rows: every slot must equal the expected value; the first
    // slot that does not is returned (else the expected value itself).
    add(R"(c3d\.header\(\)\.eventsTime\(e\))", [](auto&, const omc::C3dFile& f, const Row& row) {
      const double e = std::stod(trim_value(row.value));
      for (float t : f.header.event_times)
        if (std::fabs(t - e) > 1e-4 * std::max(1.0, std::fabs(e))) return Value(d(t));
      return Value(e);
    });
    // ezc3d reads the 18 display flags as 9 16-bit words.
    add(R"(c3d\.header\(\)\.eventsDisplay\(e\))", [](auto&, const omc::C3dFile& f, const Row& row) {
      const double e = std::stod(trim_value(row.value));
      for (const double w : display_words(f))
        if (w != e) return Value(w);
      return Value(e);
    });
    add(R"(c3d\.header\(\)\.eventsDisplay\(\)\.size\(\))",
        [](auto&, const omc::C3dFile& f, auto&) { return Value(d(display_words(f).size())); });
    // --- ezc3d parameters()
    const char* P = R"re(c3d\.parameters\(\)\.group\("(\w+)"\)\.parameter\("(\w+)"\)\.)re";
    add((std::string(P) + R"(type\(\))").c_str(), [](const std::smatch& m, const omc::C3dFile& f, auto&) {
      return Value(type_name(need_param(f, m[1], m[2]).type));
    });
    add((std::string(P) + R"(valuesAs(Int|Double)\(\)\.size\(\))").c_str(),
        [](const std::smatch& m, const omc::C3dFile& f, auto&) {
          return Value(d(need_param(f, m[1], m[2]).element_count()));
        });
    add((std::string(P) + R"(valuesAsString\(\)\.size\(\))").c_str(),
        [](const std::smatch& m, const omc::C3dFile& f, auto&) {
          return Value(d(need_param(f, m[1], m[2]).as_strings().size()));
        });
    add((std::string(P) + R"(valuesAs(Int|Double)\(\)\[(\d+)\])").c_str(),
        [](const std::smatch& m, const omc::C3dFile& f, auto&) {
          // ezc3d rewrites POINT:FRAMES to the frames it read (Optotrak).
          if (m[1] == "POINT" && m[2] == "FRAMES") return Value(d(f.frames));
          const auto& p = need_param(f, m[1], m[2]);
          const std::size_t i = std::stoul(m[4].str());
          if (m[3] == "Int") return Value(d(at(p.as_ints(), i, "value")));
          return Value(at(p.as_doubles(), i, "value"));
        });
    add((std::string(P) + R"(valuesAsString\(\)\[(\d+)\])").c_str(),
        [](const std::smatch& m, const omc::C3dFile& f, auto&) {
          return Value(at(need_param(f, m[1], m[2]).as_strings(), std::stoul(m[3].str()), "value"));
        });
    // --- ezc3d data()
    add(R"(c3d\.data\(\)\.nbFrames\(\))", [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.frames)); });
    add(R"(c3d\.data\(\)\.frame\(f\)\.points\(\)\.nbPoints\(\))",
        [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.point_count)); });
    add(R"(c3d\.data\(\)\.frame\(f\)\.analogs\(\)\.subframe\(sf\)\.nbChannels\(\))",
        [](auto&, const omc::C3dFile& f, auto&) { return Value(d(f.analog_channels)); });
    add(R"(c3d\.data\(\)\.frame\((\d+)\)\.points\(\)\.point\((\d+)\)\.([xyz])\(\))",
        [](const std::smatch& m, const omc::C3dFile& f, auto&) {
          const int fr = to_i(m[1]), p = to_i(m[2]), c = m[3].str()[0] - 'x';
          if (p >= f.point_count || fr >= f.frames) throw std::runtime_error("point/frame out of range");
          return Value(d(f.point(fr, p)[c]));
        });
    add(R"(c3d\.data\(\)\.frame\(\w+\.data\(\)\.frames\(\)\.size\(\)-(\d+)\)\.points\(\)\.point\((\d+)\)\.([xyz])\(\))",
        [](const std::smatch& m, const omc::C3dFile& f, auto&) {
          const int fr = f.frames - to_i(m[1]), p = to_i(m[2]), c = m[3].str()[0] - 'x';
          if (p >= f.point_count || fr < 0 || fr >= f.frames) throw std::runtime_error("point/frame out of range");
          return Value(d(f.point(fr, p)[c]));
        });
    add(R"(sum of x\+y\+z over all valid points.*)", [](auto&, const omc::C3dFile& f, auto&) {
      double s = 0;
      for (std::size_t i = 0; i < f.points.size(); ++i)
        if (f.residuals[i] >= 0) s += static_cast<double>(f.points[i].x()) + f.points[i].y() + f.points[i].z();
      return Value(s);
    });
    return v;
  }();
  return r;
}

// Why a row is not checked (empty: checked).
std::string skip_reason(const Row& row) {
  if (row.fact == "no_data") return "shared data absent";
  if (row.fact == "read_succeeds" || row.fact == "read_fails") return "";
  if (row.fact.find("equal to") != std::string::npos) return "";
  if (row.fact.find("HasParent") != std::string::npos) return "BTK object-tree API (HasParent)";
  if (row.fact.rfind("pf.", 0) == 0) return "force-platform maths (ezc3d modules) not modelled";
  if (row.fact.find("rotation") != std::string::npos) return "ROTATION data block not decoded";
  if (row.fact.find("emptyBlock") != std::string::npos) return "ezc3d reads reserved header words as ints";
  if (row.fact.find("parameters().checksum()") != std::string::npos)
    return "ezc3d reports a constant 80 whatever the file holds";
  if (row.fact.find("parameters().nbGroups()") != std::string::npos)
    return "ezc3d counts group ids and adds mandatory groups";
  if (row.agrees == "convention" && row.file == "ezc3d-testFiles_Kistler.c3d")
    return "ezc3d normalises Kistler's header (the raw header is reported)";
  for (const auto& r : rules()) {
    std::smatch m;
    if (std::regex_match(row.fact, m, r.pattern)) return "";
  }
  return "fact not modelled by the reader";
}

bool is_sgi(const Row& row) { return row.file.find("_sgi_") != std::string::npos; }

// The expected number: a literal, "a * b", or for the three PlugInC3D
// expression rows the own parser's trailing "=N".
std::optional<double> expected_number(const Row& row) {
  std::string v = row.value;
  static const std::regex product(R"(\s*(\d+)\s*\*\s*(\d+)\s*)");
  std::smatch m;
  if (std::regex_match(v, m, product)) return std::stod(m[1]) * std::stod(m[2]);
  v = trim_value(v);
  if (v == "true") return 1.0;
  try {
    std::size_t used = 0;
    const double x = std::stod(v, &used);
    if (used == v.size()) return x;
  } catch (...) {
  }
  static const std::regex trailing(R"(.*=\s*(-?[\d.]+)\s*$)");
  if (std::regex_match(row.own_value, m, trailing)) return std::stod(m[1]);
  return std::nullopt;
}

void compare_value(const Row& row, const Value& actual) {
  if (const auto* s = std::get_if<std::string>(&actual)) {
    EXPECT_EQ(*s, row.value) << row.assertion;
    return;
  }
  const double a = std::get<double>(actual);
  const auto e = expected_number(row);
  ASSERT_TRUE(e.has_value()) << "cannot read expected value '" << row.value << "'";
  double tol = 0.0;
  if (row.tolerance.find("ULP") != std::string::npos)
    tol = 1e-4 * std::max(1.0, std::fabs(*e));
  else if (!row.tolerance.empty())
    tol = std::stod(row.tolerance);
  else
    tol = 1e-9 * std::max(1.0, std::fabs(*e));
  EXPECT_NEAR(a, *e, tol) << row.assertion;
}

// "header and all point/analog data equal to X.c3d": same header facts and
// the same samples (int files are quantised: compared within |scale|).
void compare_files(const omc::C3dFile& a, const Row& row) {
  static const std::regex ref_re(R"(equal to (\S+\.c3d))", std::regex::icase);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(row.fact, m, ref_re));
  const Parsed& pr = parsed(m[1]);
  ASSERT_TRUE(pr.file) << "reference " << m[1] << " failed: " << pr.error << pr.other_error;
  const omc::C3dFile& b = *pr.file;
  const bool header = row.fact.find("header") != std::string::npos;
  const bool data = row.fact.find("data") != std::string::npos;
  if (header) {
    EXPECT_EQ(a.point_count, b.point_count);
    EXPECT_EQ(a.frames, b.frames);
    EXPECT_EQ(a.first_frame, b.first_frame);
    EXPECT_NEAR(a.point_rate, b.point_rate, 1e-6);
    EXPECT_EQ(a.analog_channels, b.analog_channels);
    EXPECT_EQ(a.analog_samples_per_frame, b.analog_samples_per_frame);
    EXPECT_EQ(a.header.max_interpolation_gap, b.header.max_interpolation_gap);
    EXPECT_NEAR(std::fabs(a.point_scale), std::fabs(b.point_scale), 1e-6);
  }
  if (data) {
    ASSERT_EQ(a.points.size(), b.points.size());
    ASSERT_EQ(a.analogs.size(), b.analogs.size());
    const double tol = std::max(std::fabs(a.point_scale), std::fabs(b.point_scale)) + 1e-3;
    int bad = 0;
    for (std::size_t i = 0; i < a.points.size() && bad < 5; ++i) {
      if ((a.residuals[i] < 0) != (b.residuals[i] < 0)) {
        ADD_FAILURE() << "validity differs at sample " << i, ++bad;
        continue;
      }
      if ((a.points[i] - b.points[i]).cwiseAbs().maxCoeff() > tol)
        ADD_FAILURE() << "point sample " << i << " differs", ++bad;
    }
    for (std::size_t i = 0; i < a.analogs.size() && bad < 5; ++i) {
      const double t = 1e-3 * std::max(1.0, std::fabs(static_cast<double>(b.analogs[i]))) + 1e-2;
      if (std::fabs(a.analogs[i] - b.analogs[i]) > t)
        ADD_FAILURE() << "analog sample " << i << ": " << a.analogs[i] << " vs " << b.analogs[i], ++bad;
    }
  }
}

class C3dExpected : public ::testing::TestWithParam<Row> {};

TEST_P(C3dExpected, Fact) {
  OMC_REQUIRE_DATA();
  const Row& row = GetParam();
  const std::string reason = skip_reason(row);
  if (!reason.empty()) GTEST_SKIP() << reason;
  const Parsed& p = parsed(row.file);
  ASSERT_TRUE(p.other_error.empty()) << "non-omc::Error exception: " << p.other_error;
  if (row.fact == "read_fails" && !is_sgi(row)) {
    EXPECT_FALSE(p.file) << "expected omc::Error";
    EXPECT_NE(p.error.find(row.file), std::string::npos) << "error must name the file: " << p.error;
    return;
  }
  ASSERT_TRUE(p.file) << "read failed: " << p.error;
  if (row.fact == "read_succeeds" || row.fact == "read_fails") return;  // sgi: BTK reads them
  if (row.fact.find("equal to") != std::string::npos) return compare_files(*p.file, row);
  for (const auto& r : rules()) {
    std::smatch m;
    if (!std::regex_match(row.fact, m, r.pattern)) continue;
    Value v;
    try {
      v = r.handler(m, *p.file, row);
    } catch (const std::exception& e) {
      FAIL() << "cannot evaluate: " << e.what();
    }
    compare_value(row, v);
    return;
  }
  FAIL() << "no rule";
}

std::string row_name(const ::testing::TestParamInfo<Row>& info) {
  std::string s = info.param.file + "_" + info.param.fact + "_L" + std::to_string(info.param.line);
  std::string out;
  for (char c : s) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

INSTANTIATE_TEST_SUITE_P(Rows, C3dExpected, ::testing::ValuesIn(all_rows()), row_name);

// Rows checked at least: lowering support (a rule removed, a file no longer
// read) trips this.
constexpr int kCheckedFloor = 680;

TEST(C3dExpectedSummary, CheckedRowsAboveFloor) {
  OMC_REQUIRE_DATA();
  int checked = 0;
  std::map<std::string, int> skipped;
  for (const Row& row : all_rows()) {
    const std::string r = skip_reason(row);
    if (r.empty())
      ++checked;
    else
      ++skipped[r];
  }
  int nskip = 0;
  for (auto& [r, n] : skipped) nskip += n;
  std::printf("EXPECTED.tsv: %zu rows, %d checked, %d skipped\n", all_rows().size(), checked, nskip);
  for (auto& [r, n] : skipped) std::printf("  skipped %3d: %s\n", n, r.c_str());
  EXPECT_GE(checked, kCheckedFloor);
  EXPECT_EQ(static_cast<std::size_t>(checked + nskip), all_rows().size());
}

}  // namespace
