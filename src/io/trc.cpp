// TRC reader and writer. See include/openmocap/io/trc.hpp and docs/FORMATS.md ("## TRC").
#include "openmocap/io/trc.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/text.hpp"

namespace omc {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\r' || s.front() == '\n')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r' || s.back() == '\n')) s.remove_suffix(1);
  return s;
}

// Tab-separated fields, each trimmed of spaces. A line without a tab is split
// on runs of white space instead (hand-edited files), which cannot hold
// empty fields.
std::vector<std::string_view> fields(std::string_view line) {
  std::vector<std::string_view> out;
  if (line.find('\t') != std::string_view::npos) {
    std::size_t start = 0;
    while (true) {
      const std::size_t t = line.find('\t', start);
      out.push_back(trim(line.substr(start, t == std::string_view::npos ? std::string_view::npos : t - start)));
      if (t == std::string_view::npos) break;
      start = t + 1;
    }
    return out;
  }
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t b = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

bool blank(std::string_view line) {
  return std::all_of(line.begin(), line.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); });
}

bool is_nan_token(std::string_view s) { return iequals(s, "nan") || iequals(s, "-nan") || iequals(s, "+nan"); }

}  // namespace

MarkerSequence parse_trc(std::string_view text, const std::string& name) {
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 BOM
  const std::vector<std::string_view> lines = split_lines(text);
  auto fail = [&](std::size_t index, const std::string& msg) -> Error {
    return Error::at_line(name, static_cast<std::int64_t>(index + 1), msg);
  };
  if (lines.empty() || blank(lines[0])) throw fail(0, "empty file (expected a TRC 'PathFileType' line)");
  {
    const auto f = fields(lines[0]);
    if (f.empty() || !iequals(f[0], "PathFileType"))
      throw fail(0, fmt::format("expected 'PathFileType' (a TRC file), found '{}'", f.empty() ? "" : std::string(f[0])));
  }
  if (lines.size() < 5) throw fail(lines.size(), "unexpected end of file: a TRC file has 5 header lines");

  // Header keys (line 2) and their values (line 3), found by name.
  const auto keys = fields(lines[1]);
  const auto values = fields(lines[2]);
  auto value_of = [&](std::string_view key, bool required) -> std::string_view {
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (iequals(keys[i], key)) {
        if (i >= values.size() || values[i].empty()) {
          if (!required) return {};
          throw fail(2, fmt::format("no value for {} (column {} of line 2)", key, i + 1));
        }
        return values[i];
      }
    if (required) throw fail(1, fmt::format("header field {} is missing (expected DataRate, CameraRate, NumFrames, "
                                            "NumMarkers, Units, ...)", key));
    return {};
  };
  auto number = [&](std::string_view key, bool required, double fallback) {
    const std::string_view v = value_of(key, required);
    if (v.empty()) return fallback;
    double d = 0;
    if (!parse_double(v, d) || !std::isfinite(d)) throw fail(2, fmt::format("{} is '{}' (expected a number)", key, v));
    return d;
  };
  auto count = [&](std::string_view key) {
    const double d = number(key, true, 0);
    if (d < 0 || d != std::floor(d) || d > 1e9)
      throw fail(2, fmt::format("{} is {} (expected a non-negative whole number)", key, d));
    return static_cast<std::int64_t>(d);
  };
  MarkerSequence m;
  m.source_format = "trc";
  m.fps = number("DataRate", true, 0);
  if (!(m.fps > 0)) throw fail(2, fmt::format("DataRate is {} (expected a positive rate in Hz)", m.fps));
  const std::int64_t num_frames = count("NumFrames");
  const std::int64_t K = count("NumMarkers");
  const std::string_view units = value_of("Units", true);
  const std::optional<double> parsed_unit = parse_length_unit(units);
  if (!parsed_unit) throw fail(2, fmt::format("Units is '{}' (expected mm, cm, dm, m or in)", units));
  const double unit = *parsed_unit;

  // Labels at columns 3, 6, 9, ... of line 4.
  const auto lab = fields(lines[3]);
  if (lab.size() < 2 || !iequals(lab[0], "Frame#") || !iequals(lab[1], "Time"))
    throw fail(3, "expected 'Frame#', 'Time' and the marker labels");
  for (std::size_t i = 2; i < lab.size(); ++i) {
    const bool label_column = (i - 2) % 3 == 0;
    const std::int64_t k = static_cast<std::int64_t>((i - 2) / 3);
    if (label_column && k < K) {
      if (lab[i].empty()) throw fail(3, fmt::format("marker {} has no label (column {})", k + 1, i + 1));
      m.labels.emplace_back(lab[i]);
    } else if (!lab[i].empty()) {
      if (label_column) throw fail(3, fmt::format("more labels than NumMarkers = {} ('{}' in column {})", K, lab[i], i + 1));
      throw fail(3, fmt::format("'{}' in column {}: labels go every third column (3, 6, 9, ...)", lab[i], i + 1));
    }
  }
  if (static_cast<std::int64_t>(m.labels.size()) != K)
    throw fail(3, fmt::format("{} labels but NumMarkers is {}", m.labels.size(), K));

  // Line 5 names the coordinates (X1 Y1 Z1 ...); then an optional blank line and the rows.
  const std::size_t need = 2 + 3 * static_cast<std::size_t>(K);
  std::vector<std::size_t> rows;
  for (std::size_t i = 5; i < lines.size(); ++i)
    if (!blank(lines[i])) rows.push_back(i);
  if (static_cast<std::int64_t>(rows.size()) != num_frames) {
    const std::size_t at = static_cast<std::int64_t>(rows.size()) > num_frames ? rows[num_frames] : lines.size();
    throw fail(at, fmt::format("NumFrames is {} but the file has {} data rows", num_frames, rows.size()));
  }
  m.frames = static_cast<int>(num_frames);
  const std::size_t n = rows.size() * static_cast<std::size_t>(K);
  m.positions.assign(n, Eigen::Vector3f::Zero());
  m.visible.assign(n, 0);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t li = rows[r];
    auto f = fields(lines[li]);
    while (f.size() > need && f.back().empty()) f.pop_back();  // trailing tabs
    if (f.size() != need)
      throw fail(li, fmt::format("{} fields (expected {}: Frame#, Time and X, Y, Z for {} markers)", f.size(), need, K));
    double d = 0;
    if (!parse_double(f[0], d) || !std::isfinite(d)) throw fail(li, fmt::format("frame number '{}' is not a number", f[0]));
    if (!parse_double(f[1], d) || !std::isfinite(d)) throw fail(li, fmt::format("time '{}' is not a number", f[1]));
    for (std::int64_t k = 0; k < K; ++k) {
      const std::size_t c0 = 2 + 3 * static_cast<std::size_t>(k);
      int empty = 0, nan = 0;
      double xyz[3];
      for (int c = 0; c < 3; ++c) {
        const std::string_view t = f[c0 + c];
        if (t.empty()) {
          ++empty;
        } else if (is_nan_token(t)) {
          ++nan;
        } else if (!parse_double(t, xyz[c]) || !std::isfinite(xyz[c])) {
          throw fail(li, fmt::format("marker {} ({}), column {}: '{}' is not a finite number", m.labels[k],
                                     "XYZ"[c], c0 + c + 1, t));
        }
      }
      if (empty + nan == 3) continue;  // a gap
      if (empty + nan > 0)
        throw fail(li, fmt::format("marker {}: {} of X, Y, Z empty or NaN (a gap leaves all three empty)", m.labels[k],
                                   empty + nan));
      if (xyz[0] == 0 && xyz[1] == 0 && xyz[2] == 0) continue;  // writers that zero lost markers
      const std::size_t i = r * static_cast<std::size_t>(K) + static_cast<std::size_t>(k);
      m.positions[i] = Eigen::Vector3f(static_cast<float>(xyz[0] * unit), static_cast<float>(xyz[1] * unit),
                                       static_cast<float>(xyz[2] * unit));
      if (!m.positions[i].allFinite())
        throw fail(li, fmt::format("marker {}: position out of range ({} {} {} {})", m.labels[k], xyz[0], xyz[1],
                                   xyz[2], units));
      m.visible[i] = 1;
    }
  }
  return m;
}

MarkerSequence read_trc(const std::filesystem::path& path) { return parse_trc(read_file(path), path.string()); }

std::string format_trc(const MarkerSequence& m, const TrcWriteOptions& o) {
  const std::optional<double> parsed_unit = parse_length_unit(o.units);
  if (!parsed_unit) throw Error(fmt::format("TRC units '{}' (expected mm, cm, dm, m or in)", o.units));
  const double unit = *parsed_unit;
  if (o.precision < 0 || o.precision > 12) throw Error(fmt::format("TRC precision {} (expected 0..12)", o.precision));
  if (!(m.fps > 0) || !std::isfinite(m.fps)) throw Error(fmt::format("marker rate {} Hz is not positive", m.fps));
  const std::size_t K = m.labels.size();
  const std::size_t n = static_cast<std::size_t>(std::max(0, m.frames)) * K;
  if (m.frames < 0 || m.positions.size() != n || m.visible.size() != n)
    throw Error(fmt::format("marker sequence holds {} positions and {} flags for {} frames x {} markers",
                            m.positions.size(), m.visible.size(), m.frames, K));
  for (const auto& l : m.labels)
    if (l.empty() || l.find_first_of("\t\r\n") != std::string::npos || l != trim(l))
      throw Error(fmt::format("marker label '{}' cannot be written to a TRC file (empty, a tab, a line break or "
                              "surrounding spaces)", l));
  const std::string file_name = o.file_name.empty() ? std::string("markers.trc") : o.file_name;
  std::string out;
  out.reserve(n * 3 * (o.precision + 6) + 256);
  out += fmt::format("PathFileType\t4\t(X/Y/Z)\t{}\n", file_name);
  out += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out += fmt::format("{}\t{}\t{}\t{}\t{}\t{}\t1\t{}\n", m.fps, m.fps, m.frames, K, o.units, m.fps, m.frames);
  out += "Frame#\tTime";
  for (const auto& l : m.labels) out += fmt::format("\t{}\t\t", l);
  out += "\n\t";
  for (std::size_t k = 1; k <= K; ++k) out += fmt::format("\tX{}\tY{}\tZ{}", k, k, k);
  out += "\n\n";
  const double s = 1.0 / unit;
  const int tprec = std::max(o.precision, 6);
  for (int f = 0; f < m.frames; ++f) {
    const double t = f / m.fps;
    if (!std::isfinite(t)) throw Error(fmt::format("frame {}: time {} / {} Hz is not representable", f, f, m.fps));
    out += fmt::format("{}\t{:.{}f}", f + 1, t, tprec);
    for (std::size_t k = 0; k < K; ++k) {
      const std::size_t i = static_cast<std::size_t>(f) * K + k;
      if (!m.visible[i]) {
        out += "\t\t\t";
        continue;
      }
      const Eigen::Vector3d p = m.positions[i].cast<double>();
      if (!p.allFinite()) throw Error(fmt::format("marker {} frame {}: position is not finite", m.labels[k], f));
      const Eigen::Vector3d q = o.y_up ? Eigen::Vector3d(p.x(), p.z(), -p.y()) : p;
      out += fmt::format("\t{:.{}f}\t{:.{}f}\t{:.{}f}", q.x() * s, o.precision, q.y() * s, o.precision, q.z() * s,
                         o.precision);
    }
    out += '\n';
  }
  return out;
}

void write_trc(const std::filesystem::path& path, const MarkerSequence& m, const TrcWriteOptions& o) {
  TrcWriteOptions opt = o;
  if (opt.file_name.empty()) opt.file_name = path.filename().string();
  std::string text;
  try {
    text = format_trc(m, opt);
  } catch (const Error& e) {
    throw Error::in_file(path.string(), e.message());
  }
  write_file_atomic(path, text);
}

}  // namespace omc
