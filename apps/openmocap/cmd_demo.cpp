// openmocap demo: the main job on built-in defaults. Until the solver lands
// it drives a body (procedural by default, it needs no files) through the
// built-in CMU walk, places the cmu41 markers on its skin, skins every frame
// and prints a summary; --out writes the retargeted BVH and the markers.
#include <fmt/format.h>

#include <chrono>
#include <cmath>

#include "commands.hpp"
#include "openmocap/body/body.hpp"
#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/retarget.hpp"

namespace omc::cli {
namespace {

struct DemoOptions {
  std::string body = "procedural";  ///< procedural | makehuman
  std::string motion;               ///< empty = assets/motions/walk.bvh
  std::string layout = "cmu41";
  std::string out;                  ///< folder for demo.bvh and markers.npz
  double height = 0.5;              ///< body shape height in [0, 1]
};

int run_demo(const DemoOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();

  BodyOptions bo;
  bo.shape.height = o.height;
  auto model = make_body(o.body == "makehuman" ? BodyKind::MakeHuman : BodyKind::Procedural, bo);
  auto body = model->build();
  const std::string motion_path = o.motion.empty() ? (assets_dir() / "motions" / "walk.bvh").string() : o.motion;
  MotionFile mf = read_motion(motion_path);
  RetargetSummary rs;
  RetargetOptions ro;
  ro.target_rest_root_height = body->rest_joints[0].z();
  Motion motion = retarget(mf.motion, mf.skeleton, body->skeleton, ro, &rs);
  MarkerLayout layout = MarkerLayout::builtin(o.layout);
  auto markers = attach_markers(*body, layout);
  const auto t_setup = clock::now();

  Pose pose;
  SkinWorkspace ws;
  std::vector<Vec3> marker_pos;
  std::vector<float> all_markers;
  all_markers.reserve(static_cast<size_t>(motion.frames) * markers.size() * 3);
  double min_z = 1e9, max_z = -1e9, min_foot = 1e9;
  const int lfoot = body->skeleton.index_of("LeftFoot"), rfoot = body->skeleton.index_of("RightFoot");
  for (int f = 0; f < motion.frames; ++f) {
    forward_kinematics(body->skeleton, motion, f, pose);
    skin(*body, pose, ws);
    skin_markers(markers, ws, marker_pos);
    for (const auto& v : ws.vertices) {
      min_z = std::min<double>(min_z, v.z());
      max_z = std::max<double>(max_z, v.z());
    }
    min_foot = std::min({min_foot, pose.positions[lfoot].z(), pose.positions[rfoot].z()});
    for (const auto& m : marker_pos)
      if (!m.allFinite()) throw Error(fmt::format("demo: frame {} produced a non-finite marker", f));
    for (const auto& m : marker_pos) all_markers.insert(all_markers.end(), {float(m.x()), float(m.y()), float(m.z())});
  }
  const auto t_end = clock::now();
  const double seconds = std::chrono::duration<double>(t_end - t_setup).count();
  const Vec3 travel = motion.frames > 1 ? Vec3(motion.root_positions.back() - motion.root_positions.front()) : Vec3::Zero();

  fmt::print("OpenMoCap demo\n");
  fmt::print("  body        {} ({} vertices, {} triangles, {} joints, {:.2f} m tall)\n", to_string(body->kind),
             body->vertex_count(), body->triangle_count(), body->joint_count(), body->height());
  fmt::print("  motion      {} ({} frames at {:.0f} fps, {:.1f} s; {} of {} joints matched; root scale {:.3f})\n",
             motion_path, motion.frames, motion.fps, motion.frames / motion.fps, rs.matched_joints,
             body->joint_count(), rs.root_scale);
  fmt::print("  markers     {} ({} markers on the skin)\n", layout.name(), markers.size());
  fmt::print("  travelled   {:.2f} m horizontally\n", std::hypot(travel.x(), travel.y()));
  fmt::print("  skin height {:.3f} .. {:.3f} m (lowest ankle joint {:.3f} m)\n", min_z, max_z, min_foot);
  fmt::print("  speed       {:.0f} frames/s skinning + markers (setup {:.2f} s)\n", motion.frames / seconds,
             std::chrono::duration<double>(t_setup - t0).count());

  if (!o.out.empty()) {
    std::filesystem::create_directories(o.out);
    const auto bvh = std::filesystem::path(o.out) / "demo.bvh";
    write_bvh(bvh, body->skeleton, motion, {});
    NpzArchive z;
    z["M"] = NpyArray::from_floats({size_t(motion.frames), markers.size(), 3}, all_markers.data());
    z["marker_names"] = NpyArray::from_strings({markers.size()}, layout.names());
    z["fps"] = NpyArray::scalar(static_cast<float>(motion.fps));
    const auto npz = std::filesystem::path(o.out) / "markers.npz";
    write_npz(npz, z);
    fmt::print("  wrote       {} and {}\n", bvh.string(), npz.string());
  }
  return 0;
}

}  // namespace

Runner register_demo(CLI::App& app) {
  auto* sub = app.add_subcommand("demo", "Run the main job on built-in defaults (no data needed)");
  static DemoOptions o;
  sub->add_option("--body", o.body, "procedural (built in, default) or makehuman (needs the shared assets)")
      ->check(CLI::IsMember({"procedural", "makehuman"}));
  sub->add_option("--motion", o.motion, "BVH/AMC motion (default: the built-in CMU walk)");
  sub->add_option("--layout", o.layout, "marker layout (cmu41, sfu53 or a JSON file)");
  sub->add_option("--height", o.height, "body height parameter in [0, 1]")->check(CLI::Range(0.0, 1.0));
  sub->add_option("--out", o.out, "folder for demo.bvh and markers.npz");
  return [] { return run_demo(o); };
}

}  // namespace omc::cli
