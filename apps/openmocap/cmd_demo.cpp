// openmocap demo: the main job on built-in defaults, no data needed. A body
// (procedural by default: built in code) performs the built-in CMU walk; the
// cmu41 markers sit on its skin; a simulated camera rig (sparse4) ray-traces
// which markers it sees, and the CMU-Occlu corruption (random occlusion +
// shift) is added, all in memory; the shipped solver model (models/default)
// solves every frame; JPE / JOE against the true motion and the occlusion
// rate are printed. --out (default ./openmocap-demo) gets demo.bvh (the
// solved skeleton; the true motion when there is no model), truth.bvh,
// markers.npz (the captured markers + ground truth: `openmocap solve` reads
// it) and solved.json (solver outputs, docs/FORMATS.md "## Solver outputs").
#include <fmt/format.h>

#include <chrono>
#include <cmath>

#include "commands.hpp"
#include "openmocap/body/body.hpp"
#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/capture/camera_rig.hpp"
#include "openmocap/capture/corruption.hpp"
#include "openmocap/capture/raycaster.hpp"
#include "openmocap/capture/visibility.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/json_number.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/dataset/synth.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc::cli {
namespace {

/// Minutes of training behind a model: its card's own run plus the runs of
/// the models it was initialised from (extra.init, nested), so a fine-tuned
/// model does not look like a short one.
double total_training_minutes(const ModelCard& card) {
  double s = card.training_time_s;
  const Json* init = card.extra.is_object() && card.extra.contains("init") ? &card.extra["init"] : nullptr;
  for (int depth = 0; init && init->is_object() && depth < 64; ++depth) {
    s += init->value("training_time_s", 0.0);
    init = init->contains("init") ? &(*init)["init"] : nullptr;
  }
  return s / 60.0;
}

struct DemoOptions {
  std::string body = "procedural";  ///< procedural | makehuman
  std::string motion;               ///< empty = assets/motions/walk.bvh
  std::string layout = "cmu41";
  std::string rig = "sparse4";
  std::string model;                ///< empty = models/default
  std::string out = "openmocap-demo";
  double height = 0.5;              ///< body shape height in [0, 1]
  std::uint64_t seed = 0;
  bool corruption = true;
};

int run_demo(const DemoOptions& o) {
  namespace fs = std::filesystem;
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();

  // 1. Body, markers, motion.
  BodyOptions bo;
  bo.shape.height = o.height;
  auto model = make_body(o.body == "makehuman" ? BodyKind::MakeHuman : BodyKind::Procedural, bo);
  auto body = model->build();
  const fs::path motion_path = o.motion.empty() ? assets_dir() / "motions" / "walk.bvh" : fs::path(o.motion);
  const MotionFile mf = read_capture_motion(motion_path, 0);
  RetargetSummary rs;
  const Motion motion = retarget_onto_body(mf, *body, &rs);
  const MarkerLayout layout = MarkerLayout::builtin(o.layout);
  const auto markers = attach_markers(*body, layout);
  const CameraRig rig = CameraRig::preset(o.rig);
  const int F = motion.frames, K = static_cast<int>(markers.size()), J = body->joint_count();

  // 2. Capture: skin, ray-trace visibility, corruption (in memory).
  auto raycaster = make_raycaster(embree_available() ? RaycasterKind::Embree : RaycasterKind::BruteForce);
  Pose pose;
  SkinWorkspace ws;
  std::vector<Vec3> marker_pos;
  std::vector<Eigen::Vector3f> clean(static_cast<size_t>(F) * K);
  std::vector<std::uint8_t> ray_vis(static_cast<size_t>(F) * K), cams(static_cast<size_t>(F) * K);
  std::vector<float> jt(static_cast<size_t>(F) * J * 3), jr(static_cast<size_t>(F) * J * 9);
  VisibilityOptions vo;
  for (int f = 0; f < F; ++f) {
    forward_kinematics(body->skeleton, motion, f, pose);
    compute_skinning_matrices(*body, pose, ws);
    skin_markers(markers, ws, marker_pos);
    track_body_mesh(*raycaster, *body, ws, f == 0);
    const size_t row = static_cast<size_t>(f) * K;
    compute_visibility(rig, *raycaster, marker_pos.data(), K, vo, &ray_vis[row], &cams[row]);
    for (int k = 0; k < K; ++k) {
      if (!marker_pos[k].allFinite()) throw Error(fmt::format("demo: frame {} produced a non-finite marker", f));
      clean[row + k] = marker_pos[k].cast<float>();
    }
    for (int j = 0; j < J; ++j) {
      const size_t q = static_cast<size_t>(f) * J + j;
      const Mat3 R = pose.rotations[j].toRotationMatrix();
      for (int a = 0; a < 3; ++a) {
        jt[q * 3 + a] = static_cast<float>(pose.positions[j][a]);
        for (int b = 0; b < 3; ++b) jr[q * 9 + a * 3 + b] = static_cast<float>(R(a, b));
      }
    }
  }
  CorruptionOptions co;
  co.seed = o.seed;
  if (!o.corruption) {
    co.occlusion_sigma = 0;
    co.shift_sigma = 0;
  }
  const CorruptionResult cr = corrupt_markers(F, K, clean.data(), ray_vis.data(), co);
  std::int64_t ray_hidden = 0, hidden = 0;
  for (size_t i = 0; i < ray_vis.size(); ++i) {
    ray_hidden += ray_vis[i] ? 0 : 1;
    hidden += cr.visible[i] ? 0 : 1;
  }
  const double n = static_cast<double>(ray_vis.size());
  const auto t_capture = clock::now();
  const double capture_s = std::chrono::duration<double>(t_capture - t0).count();

  fmt::print("OpenMoCap demo\n");
  fmt::print("  body        {} ({} vertices, {} triangles, {} joints, {:.2f} m tall)\n", to_string(body->kind),
             body->vertex_count(), body->triangle_count(), body->joint_count(), body->height());
  fmt::print("  motion      {} ({} frames at {:.0f} fps, {:.1f} s; {} of {} joints matched; root scale {:.3f})\n",
             motion_path.string(), F, motion.fps, F / motion.fps, rs.matched_joints, body->joint_count(), rs.root_scale);
  fmt::print("  markers     {} ({} markers on the skin)\n", layout.name(), K);
  fmt::print("  capture     rig {} ({} cameras): ray-traced occlusion {:.1f} %, with random occlusion {:.1f} % "
             "of marker samples ({:.2f} s)\n",
             o.rig, rig.size(), 100.0 * ray_hidden / n, 100.0 * hidden / n, capture_s);

  // 3. Outputs of the capture part.
  const fs::path out = o.out;
  fs::create_directories(out);
  NpzArchive z;
  {
    std::vector<float> m1(static_cast<size_t>(F) * K * 3), m(m1.size());
    for (size_t i = 0; i < clean.size(); ++i)
      for (int a = 0; a < 3; ++a) {
        m[i * 3 + a] = clean[i][a];
        m1[i * 3 + a] = cr.visible[i] ? cr.positions[i][a] : 0.0f;
      }
    std::vector<std::int32_t> parents(body->skeleton.parents().begin(), body->skeleton.parents().end());
    z["M1"] = NpyArray::from_floats({size_t(F), size_t(K), 3}, m1.data());
    z["M"] = NpyArray::from_floats({size_t(F), size_t(K), 3}, m.data());
    z["visible"] = NpyArray::from_uint8({size_t(F), size_t(K)}, cr.visible.data());
    z["J_t"] = NpyArray::from_floats({size_t(F), size_t(J), 3}, jt.data());
    z["J_R"] = NpyArray::from_floats({size_t(F), size_t(J), 3, 3}, jr.data());
    z["parents"] = NpyArray::from_int32({size_t(J)}, parents.data());
    z["joint_names"] = NpyArray::from_strings({size_t(J)}, body->skeleton.names());
    z["marker_names"] = NpyArray::from_strings({size_t(K)}, layout.names());
    z["fps"] = NpyArray::scalar(static_cast<float>(motion.fps));
  }
  write_npz(out / "markers.npz", z);
  write_bvh(out / "truth.bvh", body->skeleton, motion, {});

  // 4. Solve with the shipped model.
  const fs::path model_dir = o.model.empty() ? default_model_dir() : fs::path(o.model);
  if (!fs::exists(model_card_path(model_dir)) || !fs::exists(model_weights_path(model_dir))) {
    write_bvh(out / "demo.bvh", body->skeleton, motion, {});
    fmt::print("  solver      no model at {} (model.json + model.npz): skipped the solve. Train one with\n"
               "              `openmocap train`, or pass --model DIR. demo.bvh is the true motion.\n",
               model_dir.string());
    fmt::print("  wrote       {}: demo.bvh, truth.bvh, markers.npz\n", out.string());
    return 0;
  }
  const SolverModel solver = SolverModel::load(model_dir);
  const Take take = read_take(out / "markers.npz", solver.config());
  const TakeSolution s = solve_take(solver, take);
  const Skeleton sk = solved_skeleton(solver, s);
  const Motion solved = solved_motion(sk, s);
  write_bvh(out / "demo.bvh", sk, solved, {});
  Json data = solution_json(solver, take, s);
  save_json(out / "solved.json", data);
  const Json met = data.value("metrics", Json::object());
  fmt::print("  solver      {} (width {}, {} + {} blocks; trained {:.0f} min in all) at {:.0f} frames/s\n",
             model_dir.string(), solver.config().width, solver.config().depth, solver.config().rot_depth,
             total_training_minutes(solver.card()), s.seconds > 0 ? F / s.seconds : 0.0);
  fmt::print("  accuracy    JPE {} cm, JOE {} deg; markers: occluded {} cm, visible {} cm ({} frames unsolved)\n",
             format_json_number(met.value("jpe_cm", Json())), format_json_number(met.value("joe_deg", Json())),
             format_json_number(met.value("marker_occluded_cm", Json())),
             format_json_number(met.value("marker_visible_cm", Json())), s.invalid_frames);
  fmt::print("  wrote       {}: demo.bvh (solved), truth.bvh, markers.npz, solved.json\n", out.string());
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
  sub->add_option("--rig", o.rig, "camera rig preset or JSON (default sparse4)");
  sub->add_option("--model", o.model, "solver model folder (default models/default)");
  sub->add_option("--height", o.height, "body height parameter in [0, 1]")->check(CLI::Range(0.0, 1.0));
  sub->add_option("--seed", o.seed, "corruption seed");
  sub->add_flag("!--no-corruption", o.corruption, "ray-traced occlusion only (no random occlusion or shift)");
  sub->add_option("--out", o.out, "output folder (default ./openmocap-demo)");
  return [] { return run_demo(o); };
}

}  // namespace omc::cli
