// openmocap convert INPUT --out FILE: a motion file we read (BVH, ASF/AMC) to
// BVH, in the units and up axis the target tool expects; or a marker file
// (C3D, TRC) to C3D or TRC, chosen by the extensions of INPUT and --out.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/c3d_writer.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/io/trc.hpp"
#include "openmocap/take/exports.hpp"

namespace omc::cli {
namespace {

namespace fs = std::filesystem;

std::string extension(const std::string& p) {
  std::string e = fs::path(p).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

bool is_marker_ext(const std::string& e) { return e == ".c3d" || e == ".trc"; }

struct Cut {
  int first = 0, count = -1;
  std::string input;
  int frames(int total) const {
    if (first > total)
      throw Error(fmt::format("--first {} is past the last frame of {} ({} frames)", first, input, total));
    return count < 0 ? total - first : std::min(count, total - first);
  }
};

MarkerSequence cut_markers(const MarkerSequence& m, const Cut& cut) {
  const int n = cut.frames(m.frames);
  if (cut.first == 0 && n == m.frames) return m;
  MarkerSequence out = m;
  const std::size_t K = m.labels.size();
  const auto b = static_cast<std::ptrdiff_t>(cut.first * K), e = static_cast<std::ptrdiff_t>((cut.first + n) * K);
  out.frames = n;
  out.positions.assign(m.positions.begin() + b, m.positions.begin() + e);
  out.visible.assign(m.visible.begin() + b, m.visible.begin() + e);
  if (!m.residual.empty()) out.residual.assign(m.residual.begin() + b, m.residual.begin() + e);
  return out;
}

// Frames [first, first + n) of a C3D: points, residuals, masks and analogs;
// the first frame number moves with the cut (events keep their times).
C3dFile cut_c3d(const C3dFile& f, const Cut& cut) {
  const int n = cut.frames(f.frames);
  if (cut.first == 0 && n == f.frames) return f;
  C3dFile out = f;
  const std::size_t P = f.point_count;
  auto slice = [&](auto& dst, const auto& src, std::size_t per_frame) {
    dst.assign(src.begin() + static_cast<std::ptrdiff_t>(cut.first * per_frame),
               src.begin() + static_cast<std::ptrdiff_t>((cut.first + n) * per_frame));
  };
  slice(out.points, f.points, P);
  slice(out.residuals, f.residuals, P);
  slice(out.camera_masks, f.camera_masks, P);
  slice(out.analogs, f.analogs, static_cast<std::size_t>(f.analog_channels) * f.analog_samples_per_frame);
  out.frames = out.frames_claimed = n;
  out.first_frame = f.first_frame + cut.first;
  out.last_frame = out.first_frame + n - 1;
  return out;
}

}  // namespace

Runner register_convert(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "convert", "Convert a motion file (BVH, ASF/AMC) to BVH, or a marker file (C3D, TRC) to C3D or TRC");
  static std::string input, output, units = "cm", up = "y";
  static int first = 0, count = -1, precision = 6;
  static CLI::Option *units_opt = nullptr, *up_opt = nullptr;
  sub->add_option("INPUT", input, "BVH, AMC (with its .asf beside it), C3D or TRC")->required();
  sub->add_option("--out", output, "output: .bvh for motion files; .c3d or .trc for marker files")->required();
  units_opt = sub->add_option("--units", units,
                              "length unit of the output (cm, m, mm, in); BVH default cm, TRC and new C3D default mm")
                  ->check(CLI::IsMember({"cm", "m", "mm", "in"}));
  up_opt = sub->add_option("--up", up,
                           "up axis of the output (y: Blender/MotionBuilder/OpenSim, z); BVH default y, TRC default z "
                           "(no rotation)")
               ->check(CLI::IsMember({"y", "z"}));
  sub->add_option("--first", first, "first frame to keep (0-based)")->check(CLI::NonNegativeNumber);
  sub->add_option("--frames", count, "number of frames to keep (default: all)");
  sub->add_option("--precision", precision, "decimals written (6 keeps 1e-6 of a unit)")->check(CLI::Range(1, 12));
  return [] {
    const std::string in_ext = extension(input), out_ext = extension(output);
    const Cut cut{first, count, input};
    const bool units_given = units_opt->count() > 0, up_given = up_opt->count() > 0;
    if (is_marker_ext(in_ext)) {
      if (!is_marker_ext(out_ext))
        throw Error::in_file(output, fmt::format("a marker file ({}) converts to .c3d or .trc, not '{}' (solve it first "
                                                 "for a skeleton: openmocap solve)",
                                                 input, out_ext));
      if (out_ext == ".trc") {
        MarkerSequence m = cut_markers(in_ext == ".c3d" ? read_c3d_markers(input) : read_trc(input), cut);
        TrcWriteOptions o;
        o.units = units_given ? units : "mm";
        o.y_up = up_given && up == "y";
        o.precision = precision;
        write_trc(output, m, o);
        fmt::print("{}: {} frames, {} markers -> {} ({}, {} up)\n", input, m.frames, m.marker_count(), output, o.units,
                   o.y_up ? "Y" : "Z");
        return 0;
      }
      if (up_given && up == "y")
        throw Error("--up y is not supported for C3D output (C3D keeps the capture's axes)");
      if (in_ext == ".c3d") {
        if (units_given) throw Error("--units is not supported for C3D -> C3D (the original POINT:UNITS are kept)");
        const C3dFile c = cut_c3d(read_c3d(input), cut);
        write_c3d(output, c);
        fmt::print("{}: {} frames, {} points, {} analog channels -> {}\n", input, c.frames, c.point_count,
                   c.analog_channels, output);
        return 0;
      }
      const MarkerSequence m = cut_markers(read_trc(input), cut);
      C3dFromMarkersOptions o;
      o.units = units_given ? units : "mm";
      write_c3d(output, c3d_with_markers(nullptr, m, {}, o));
      fmt::print("{}: {} frames, {} markers -> {} ({})\n", input, m.frames, m.marker_count(), output, o.units);
      return 0;
    }
    if (is_marker_ext(out_ext))
      throw Error::in_file(input, fmt::format("only marker files (.c3d, .trc) convert to '{}'", out_ext));
    MotionFile mf = read_motion(input);
    Motion& m = mf.motion;
    const int n = cut.frames(m.frames);
    Motion cut_motion = Motion::identity(n, m.joints, m.fps);
    for (int f = 0; f < n; ++f) {
      cut_motion.root_positions[f] = m.root_positions[first + f];
      for (int j = 0; j < m.joints; ++j) cut_motion.rotation(f, j) = m.rotation(first + f, j);
    }
    BvhExportOptions axes;
    axes.units = units;
    axes.up = up;
    BvhWriteOptions o = bvh_write_options(axes);
    o.precision = precision;
    write_bvh(output, mf.skeleton, cut_motion, o);
    fmt::print("{}: {} frames, {} joints -> {}\n", input, n, mf.skeleton.size(), output);
    return 0;
  };
}

}  // namespace omc::cli
