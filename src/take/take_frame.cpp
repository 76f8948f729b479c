// Units and up-axis detection of real takes (take_frame.hpp).
#include "openmocap/take/take_frame.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/core/text.hpp"

namespace omc {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Frames looked at by the detectors: evenly spaced, at most `n`, so a long
// take costs no more than a short one.
std::vector<int> sample_frames(int frames, int n) {
  std::vector<int> f;
  if (frames <= 0) return f;
  const int step = std::max(1, frames / n);
  for (int i = 0; i < frames; i += step) f.push_back(i);
  return f;
}

double frame_extent(const Take& t, int f) {
  double best = 0;
  const size_t o = static_cast<size_t>(f) * t.markers;
  for (int a = 0; a < t.markers; ++a) {
    if (!t.visible[o + a]) continue;
    for (int b = a + 1; b < t.markers; ++b)
      if (t.visible[o + b]) best = std::max(best, static_cast<double>((t.positions[o + a] - t.positions[o + b]).norm()));
  }
  return best;
}

double median_extent(const Take& t, double scale) {
  std::vector<double> e;
  for (int f : sample_frames(t.frames, 300)) {
    const double x = frame_extent(t, f);
    if (x > 0) e.push_back(x * scale);
  }
  return median(e);
}

enum class Part { Other, Head, Foot };

std::vector<Part> body_parts(const std::vector<std::string>& names, const std::string& layout) {
  std::vector<Part> parts(names.size(), Part::Other);
  bool from_layout = false;
  try {
    const MarkerLayout l = MarkerLayout::builtin(layout);
    for (size_t k = 0; k < names.size(); ++k)
      if (auto i = l.find(names[k])) {
        const std::string& at = l.marker(*i).landmark.at;
        if (at == "Head" || at == "Neck1") parts[k] = Part::Head;
        if (at == "LeftFoot" || at == "RightFoot" || at == "LeftToeBase" || at == "RightToeBase") parts[k] = Part::Foot;
        from_layout = true;
      }
  } catch (const Error&) {
  }
  if (from_layout) return parts;
  // Unknown layout: Vicon-style names.
  for (size_t k = 0; k < names.size(); ++k) {
    const std::string n = to_lower(names[k]);
    auto has = [&](const char* s) { return n.find(s) != std::string::npos; };
    if (has("head") || has("fhd") || has("bhd")) parts[k] = Part::Head;
    if (has("toe") || has("hee") || has("hel") || has("ank") || has("mt5") || has("mt1") || has("foot"))
      parts[k] = Part::Foot;
  }
  return parts;
}

const std::array<const char*, 6> kAxes = {"x", "y", "z", "-x", "-y", "-z"};

std::string axis_name(int axis, bool negative) { return kAxes[axis + (negative ? 3 : 0)]; }

}  // namespace

double metres_per_unit(const std::string& unit) {
  if (const auto metres = parse_length_unit(unit)) return *metres;
  throw Error("unknown unit '" + unit + "' (expected m, dm, cm, mm or in)");
}

Mat3 rotation_to_z_up(const std::string& up) {
  Mat3 R;
  const std::string u = to_lower(up);
  // Rows: the new x, y, z as combinations of the old coordinates.
  if (u == "z" || u == "+z")
    R.setIdentity();
  else if (u == "y" || u == "+y")
    R << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // (x, -z, y)
  else if (u == "x" || u == "+x")
    R << 0, 0, -1, 0, 1, 0, 1, 0, 0;  // (-z, y, x)
  else if (u == "-z")
    R << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // (x, -y, -z)
  else if (u == "-y")
    R << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // (x, z, -y)
  else if (u == "-x")
    R << 0, 0, 1, 0, 1, 0, -1, 0, 0;  // (z, y, -x)
  else
    throw Error("unknown up axis '" + up + "' (expected x, y, z, -x, -y or -z)");
  return R;
}

TakeFrameReport normalise_take_frame(Take& t, const std::vector<std::string>& names, const std::string& layout,
                                     const TakeFrameOptions& o) {
  TakeFrameReport r;
  if (static_cast<int>(names.size()) != t.markers) throw Error("normalise_take_frame: marker names do not match the take");
  r.file_units = t.units.empty() ? std::string("m") : to_lower(t.units);
  double file_mpu = 1.0;
  try {
    file_mpu = metres_per_unit(r.file_units);
  } catch (const Error&) {
    r.file_units = "m";
  }
  // --- units
  const double raw_extent = median_extent(t, 1.0);
  const bool have_extent = std::isfinite(raw_extent) && raw_extent > 0;
  if (to_lower(o.units) != "auto") {
    r.units = to_lower(o.units);
    r.scale = metres_per_unit(r.units) / file_mpu;
    r.units_reason = fmt::format("--units {}: the file's numbers taken as {} (the file says {})", r.units, r.units,
                                 r.file_units);
  } else {
    r.units = r.file_units;
    r.units_reason = fmt::format("the file's units ({})", r.file_units);
    if (have_extent && (raw_extent < o.min_extent_m || raw_extent > o.max_extent_m)) {
      // The unit that makes the body closest to 1.7 m (log scale).
      std::string best;
      double best_err = INFINITY;
      for (const char* u : {"m", "dm", "cm", "mm", "in"}) {
        const double e = raw_extent * metres_per_unit(u) / file_mpu;
        const double err = std::fabs(std::log(e / 1.7));
        if (err < best_err) {
          best_err = err;
          best = u;
        }
      }
      const double s = metres_per_unit(best) / file_mpu;
      const double e = raw_extent * s;
      if (e >= o.min_extent_m && e <= o.max_extent_m && best != r.file_units) {
        r.warnings.push_back(fmt::format("the body extent is {:.4g} m in the file's units ({}): implausible for a "
                                         "person; taking the numbers as {} (extent {:.2f} m); pass --units to override",
                                         raw_extent, r.file_units, best, e));
        r.units = best;
        r.scale = s;
        r.units_reason = fmt::format("data check: the file says {}, but a {:.4g} m body is implausible; {} gives "
                                     "{:.2f} m", r.file_units, raw_extent, best, e);
      } else {
        r.warnings.push_back(fmt::format("the body extent is {:.4g} m: implausible for a person and no unit fixes it; "
                                         "kept as {}", raw_extent, r.file_units));
      }
    } else if (have_extent) {
      r.units_reason += fmt::format(", body extent {:.2f} m is plausible", raw_extent);
    }
  }
  r.extent_m = have_extent ? raw_extent * r.scale : 0.0;
  if (r.scale != 1.0)
    for (auto& p : t.positions) p *= static_cast<float>(r.scale);

  // --- up axis
  if (to_lower(o.up) != "auto") {
    r.up = to_lower(o.up);
    if (r.up[0] == '+') r.up = r.up.substr(1);
    r.rotation = rotation_to_z_up(r.up);
    r.up_reason = "--up " + r.up;
  } else {
    const auto parts = body_parts(names, layout);
    std::array<std::vector<double>, 3> comp;
    for (int f : sample_frames(t.frames, 600)) {
      Vec3 head = Vec3::Zero(), foot = Vec3::Zero();
      int nh = 0, nf = 0;
      const size_t off = static_cast<size_t>(f) * t.markers;
      for (int k = 0; k < t.markers; ++k) {
        if (!t.visible[off + k]) continue;
        if (parts[k] == Part::Head) head += t.positions[off + k].cast<double>(), ++nh;
        if (parts[k] == Part::Foot) foot += t.positions[off + k].cast<double>(), ++nf;
      }
      if (nh && nf) {
        const Vec3 d = head / nh - foot / nf;
        for (int a = 0; a < 3; ++a) comp[a].push_back(d[a]);
      }
    }
    bool decided = false;
    if (comp[0].size() >= 3) {
      Vec3 m(median(comp[0]), median(comp[1]), median(comp[2]));
      int ax = 0;
      m.cwiseAbs().maxCoeff(&ax);
      const double a = std::fabs(m[ax]);
      double other = 0;
      for (int i = 0; i < 3; ++i)
        if (i != ax) other = std::max(other, std::fabs(m[i]));
      if (a > 0.3 && a > 2.0 * other) {
        r.up = axis_name(ax, m[ax] < 0);
        r.up_reason = fmt::format("head markers sit {:.2f} m above the foot markers along {} (median over {} frames)",
                                  a, r.up, comp[0].size());
        decided = true;
      }
    }
    if (!decided) {
      // Dominant spread: a person is taller than wide or deep, and most of
      // the markers are above mid-height (torso, arms, head).
      std::array<std::vector<double>, 3> range, skew;
      for (int f : sample_frames(t.frames, 600)) {
        const size_t off = static_cast<size_t>(f) * t.markers;
        std::array<std::vector<double>, 3> v;
        for (int k = 0; k < t.markers; ++k)
          if (t.visible[off + k])
            for (int a = 0; a < 3; ++a) v[a].push_back(t.positions[off + k][a]);
        if (v[0].size() < 3) continue;
        for (int a = 0; a < 3; ++a) {
          const auto [lo, hi] = std::minmax_element(v[a].begin(), v[a].end());
          const double rg = *hi - *lo;
          range[a].push_back(rg);
          skew[a].push_back(rg > 0 ? (median(v[a]) - 0.5 * (*hi + *lo)) / rg : 0.0);
        }
      }
      if (range[0].empty()) {
        r.up = "z";
        r.up_reason = "no frame with visible markers: kept Z up";
      } else {
        Vec3 m(median(range[0]), median(range[1]), median(range[2]));
        int ax = 0;
        m.maxCoeff(&ax);
        const bool neg = median(skew[ax]) < 0;
        r.up = axis_name(ax, neg);
        r.up_reason = fmt::format("largest spread of the markers along {} ({:.2f} m; no head/foot markers to "
                                  "compare): low confidence, pass --up to override", axis_name(ax, false), m[ax]);
        r.warnings.push_back("up axis guessed from the marker spread (" + r.up + "): pass --up to be sure");
      }
    }
    r.rotation = rotation_to_z_up(r.up);
  }
  if (!r.rotation.isIdentity()) {
    const Eigen::Matrix3f R = r.rotation.cast<float>();
    for (auto& p : t.positions) p = R * p;
    r.warnings.push_back(fmt::format("the take is {} up: rotated to Z up", r.up));
  }
  if ((r.scale != 1.0 || !r.rotation.isIdentity()) && !t.gt_joints.empty()) {
    t.gt_joints.clear();
    t.gt_rotations.clear();
    t.gt_markers.clear();
    r.warnings.push_back("the take's ground truth was dropped: it is in the unconverted frame");
  }
  return r;
}

void slice_take(Take& t, int first, int count) {
  if (first < 0) throw Error("--first must be >= 0");
  if (first == 0 && (count < 0 || count >= t.frames)) return;
  if (first >= t.frames) throw Error::in_file(t.source, fmt::format("--first {} is past the take ({} frames)", first, t.frames));
  const int n = count < 0 ? t.frames - first : std::min(count, t.frames - first);
  auto cut = [&](auto& v, int per) {
    if (v.empty()) return;
    using V = std::decay_t<decltype(v)>;
    V s(v.begin() + static_cast<std::ptrdiff_t>(first) * per, v.begin() + static_cast<std::ptrdiff_t>(first + n) * per);
    v.swap(s);
  };
  const int K = t.markers;
  const int J = t.gt_joints.empty() ? 0 : static_cast<int>(t.gt_joints.size() / t.frames);
  cut(t.positions, K);
  cut(t.visible, K);
  cut(t.gt_joints, J);
  cut(t.gt_rotations, J);
  cut(t.gt_markers, K);
  t.frames = n;
}

}  // namespace omc
