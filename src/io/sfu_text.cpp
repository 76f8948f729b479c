// SFU text export reader. See include/openmocap/io/sfu_text.hpp.
#include "openmocap/io/sfu_text.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"

namespace omc {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_tabs(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t t = line.find('\t', start);
    if (t == std::string_view::npos) {
      out.push_back(line.substr(start));
      return out;
    }
    out.push_back(line.substr(start, t - start));
    start = t + 1;
  }
}

bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(v);
}

}  // namespace

MarkerSequence parse_sfu_text(std::string_view text, const std::string& name, double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) throw Error(fmt::format("{}: frame rate must be positive (got {})", name, fps));
  const std::vector<std::string_view> lines = split_lines(text);
  std::size_t i = 0;
  while (i < lines.size() && trim(lines[i]).empty()) ++i;
  if (i == lines.size()) throw Error::in_file(name, "empty file: expected a 'Frames' header line");
  const std::int64_t header_line = static_cast<std::int64_t>(i) + 1;
  const auto header = split_tabs(lines[i]);
  if (trim(header[0]) != "Frames")
    throw Error::at_line(name, header_line, "expected the header line to start with 'Frames'");
  // Columns: Frames, then per marker "<label> X", "<label> Y", "<label> Z", "".
  MarkerSequence m;
  m.source_format = "sfu";
  m.fps = fps;
  m.up_axis = "y";
  // 1 + 4K columns (with the last marker's separator) or 4K (without).
  const std::size_t n = header.size();
  std::size_t K = 0;
  if (n >= 5 && (n - 1) % 4 == 0)
    K = (n - 1) / 4;
  else if (n >= 4 && n % 4 == 0)
    K = n / 4;
  else
    throw Error::at_line(name, header_line,
                         fmt::format("{} columns: expected 'Frames' then X, Y, Z and an empty column per marker", n));
  for (std::size_t k = 0; k < K; ++k) {
    static const char* axes[3] = {" X", " Y", " Z"};
    std::string label;
    for (int a = 0; a < 3; ++a) {
      const std::string_view col = trim(header[1 + 4 * k + a]);
      if (col.size() < 3 || col.substr(col.size() - 2) != axes[a])
        throw Error::at_line(name, header_line,
                             fmt::format("column {}: expected '<marker>{}' but found '{}'", 2 + 4 * k + a, axes[a], col));
      const std::string l(col.substr(0, col.size() - 2));
      if (a == 0)
        label = l;
      else if (l != label)
        throw Error::at_line(name, header_line,
                             fmt::format("column {}: marker '{}' where '{}' was expected", 2 + 4 * k + a, l, label));
    }
    if (1 + 4 * k + 3 < header.size() && !trim(header[1 + 4 * k + 3]).empty())
      throw Error::at_line(name, header_line, fmt::format("column {}: expected an empty separator column", 2 + 4 * k + 3));
    m.labels.push_back(label);
  }
  const std::size_t full = 1 + 4 * K;  // with the trailing separator
  for (++i; i < lines.size(); ++i) {
    if (trim(lines[i]).empty()) continue;
    const std::int64_t ln = static_cast<std::int64_t>(i) + 1;
    const auto f = split_tabs(lines[i]);
    if (f.size() != full && f.size() != full - 1)
      throw Error::at_line(name, ln, fmt::format("{} columns, expected {} (as in the header)", f.size(), full));
    double frame_no = 0;
    if (!parse_double(trim(f[0]), frame_no) || frame_no != std::floor(frame_no))
      throw Error::at_line(name, ln, fmt::format("frame number '{}' is not an integer", trim(f[0])));
    for (std::size_t k = 0; k < K; ++k) {
      double v[3];
      bool blank = false;
      for (int a = 0; a < 3; ++a) {
        const std::string_view s = trim(f[1 + 4 * k + a]);
        if (s.empty()) {
          blank = true;
          v[a] = 0;
          continue;
        }
        if (!parse_double(s, v[a]))
          throw Error::at_line(name, ln,
                               fmt::format("column {} ({} {}): '{}' is not a number", 2 + 4 * k + a, m.labels[k],
                                           "XYZ"[a], s));
      }
      if (4 * k + 4 < f.size() && !trim(f[4 * k + 4]).empty())
        throw Error::at_line(name, ln, fmt::format("column {}: expected an empty separator column", 4 * k + 5));
      const bool missing = blank || (v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0);
      if (missing) {
        m.positions.emplace_back(Eigen::Vector3f::Zero());
        m.visible.push_back(0);
      } else {
        // mm -> m, Y-up -> Z-up
        m.positions.emplace_back(static_cast<float>(v[0] * 0.001), static_cast<float>(-v[2] * 0.001),
                                 static_cast<float>(v[1] * 0.001));
        m.visible.push_back(1);
      }
    }
    ++m.frames;
  }
  return m;
}

MarkerSequence read_sfu_text(const std::filesystem::path& path, double fps) {
  return parse_sfu_text(read_file(path), path.string(), fps);
}

}  // namespace omc
