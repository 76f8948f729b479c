// openmocap convert INPUT --out FILE.bvh: any motion file we read (BVH,
// ASF/AMC) to BVH, in the units and up axis the target tool expects.
#include <fmt/format.h>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/motion_file.hpp"

namespace omc::cli {

Runner register_convert(CLI::App& app) {
  auto* sub = app.add_subcommand("convert", "Convert a motion file (BVH, ASF/AMC) to BVH");
  static std::string input, output, units = "cm", up = "y";
  static int first = 0, count = -1, precision = 6;
  sub->add_option("INPUT", input, "BVH or AMC (with its .asf beside it)")->required();
  sub->add_option("--out", output, "output .bvh")->required();
  sub->add_option("--units", units, "length unit of the output (cm, m, mm, in)")
      ->check(CLI::IsMember({"cm", "m", "mm", "in"}));
  sub->add_option("--up", up, "up axis of the output (y: Blender/MotionBuilder import default, z)")
      ->check(CLI::IsMember({"y", "z"}));
  sub->add_option("--first", first, "first frame to keep (0-based)")->check(CLI::NonNegativeNumber);
  sub->add_option("--frames", count, "number of frames to keep (default: all)");
  sub->add_option("--precision", precision, "decimals written (6 keeps 1e-6 of a unit)")->check(CLI::Range(1, 12));
  return [] {
    MotionFile mf = read_motion(input);
    Motion& m = mf.motion;
    if (first > m.frames) throw Error(fmt::format("--first {} is past the last frame of {} ({} frames)", first, input, m.frames));
    const int n = count < 0 ? m.frames - first : std::min(count, m.frames - first);
    Motion cut = Motion::identity(n, m.joints, m.fps);
    for (int f = 0; f < n; ++f) {
      cut.root_positions[f] = m.root_positions[first + f];
      for (int j = 0; j < m.joints; ++j) cut.rotation(f, j) = m.rotation(first + f, j);
    }
    BvhWriteOptions o;
    o.units_per_metre = units == "cm" ? 100 : units == "mm" ? 1000 : units == "in" ? 1 / 0.0254 : 1;
    o.y_up = up == "y";
    o.precision = precision;
    write_bvh(output, mf.skeleton, cut, o);
    fmt::print("{}: {} frames, {} joints -> {}\n", input, n, mf.skeleton.size(), output);
    return 0;
  };
}

}  // namespace omc::cli
