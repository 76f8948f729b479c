// openmocap ik: the optimisation baseline (Ceres). Calibrates the subject
// (from ground truth, from the take's first frames, or the model's mean
// template), solves every frame by IK, writes a BVH; on a shard with ground
// truth prints JPE / JOE (solver/metrics.hpp, as `openmocap eval`) and the
// neighbour fill's marker error on the occluded markers.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>

#include "commands.hpp"
#include "openmocap/baselines/calibration.hpp"
#include "openmocap/baselines/hybrid.hpp"
#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/baselines/neighbour_fill.hpp"
#include "openmocap/baselines/subject.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/json_number.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/solver/metrics.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc::cli {
namespace {

void truncate(Take& t, int frames) {
  if (frames <= 0 || frames >= t.frames) return;
  const size_t F = static_cast<size_t>(frames), K = static_cast<size_t>(t.markers);
  t.positions.resize(F * K);
  t.visible.resize(F * K);
  if (!t.gt_joints.empty()) {
    const size_t J = t.gt_joints.size() / static_cast<size_t>(t.frames);
    t.gt_joints.resize(F * J);
    t.gt_rotations.resize(F * J);
  }
  if (!t.gt_markers.empty()) t.gt_markers.resize(F * K);
  t.frames = frames;
}

double r4(double v) { return std::isfinite(v) ? std::round(v * 1e4) / 1e4 : v; }

}  // namespace

Runner register_ik(CLI::App& app) {
  auto* sub = app.add_subcommand("ik", "Optimisation baseline: calibrate the subject, solve every frame by IK (Ceres)");
  static std::string input, model, out, json_out, calibrate = "markers", loss = "huber", bones_from;
  static int calib_frames = 240, calib_solve_frames = 40, frames = 0, max_iterations = IkOptions{}.max_iterations, gap = 30;
  static double smooth = 0.0, robust_mm = 10.0, prior = 0.002, tolerance = IkOptions{}.function_tolerance;
  static int calib_iterations = CalibrationOptions{}.max_iterations;
  static bool hybrid = false, no_network_init = false;
  static double fill_weight = HybridOptions{}.fill_weight;
  static double scale_sigma = CalibrationOptions{}.scale_sigma, offset_sigma_mm = CalibrationOptions{}.offset_sigma_m * 1000;
  sub->add_option("input", input, "Take: .npz (dataset shard or markers) or .c3d")->required();
  sub->add_option("--model", model, "Model folder whose card gives names, layout and the template subject "
                                    "(default models/default)");
  sub->add_option("--out", out, "Output BVH file")->required();
  sub->add_option("--json", json_out, "Write the result JSON here ('-' for stdout)");
  sub->add_option("--calibrate", calibrate,
                  "Subject calibration: gt (the shard's J_t/J_R/M), markers (the first --calib-frames frames), "
                  "template (the model's mean body, no calibration)")
      ->check(CLI::IsMember({"gt", "markers", "template"}));
  sub->add_option("--calib-frames", calib_frames, "Calibration segment: the first N frames (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--calib-solve-frames", calib_solve_frames, "Markers calibration: frames in the joint problem")
      ->check(CLI::PositiveNumber);
  sub->add_option("--frames", frames, "Solve only the first N frames (0: all)")->check(CLI::NonNegativeNumber);
  sub->add_option("--smooth", smooth, "Temporal smoothness weight (m per rad; 0: off)")->check(CLI::NonNegativeNumber);
  sub->add_option("--pose-prior", prior, "Rest-pose prior weight on weakly seen joints (m per rad)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--loss", loss, "Robust loss: huber, cauchy or squared")
      ->check(CLI::IsMember({"huber", "cauchy", "squared"}));
  sub->add_option("--robust-mm", robust_mm, "Robust loss scale, millimetres")->check(CLI::PositiveNumber);
  sub->add_option("--max-iterations", max_iterations, "LM iterations per frame")->check(CLI::PositiveNumber);
  sub->add_option("--tolerance", tolerance, "LM stops when the cost falls by less than this fraction")
      ->check(CLI::PositiveNumber);
  sub->add_option("--calib-scale-sigma", scale_sigma, "Markers calibration: prior spread of a bone's scale")
      ->check(CLI::PositiveNumber);
  sub->add_option("--calib-offset-sigma-mm", offset_sigma_mm, "Markers calibration: prior spread of a marker offset, mm")
      ->check(CLI::PositiveNumber);
  sub->add_option("--bones-from", bones_from,
                  "Markers calibration: take each marker's bone from the ground-truth calibration of this other "
                  "shard (a training shard: the layout's bone table; else the layout's first listed segment)");
  sub->add_option("--calib-iterations", calib_iterations, "Markers calibration: LM iterations of the joint problem")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--hybrid", hybrid,
                "Hybrid: the --model network's solution (an openmocap solver) is the initial guess and the "
                "occlusion fill of the IK; the JSON gets \"hybrid\" counters and the network's own \"network_metrics\"");
  sub->add_option("--fill-weight", fill_weight, "Hybrid: weight of a network-filled marker (observed: 1; 0: no fill)")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--no-network-init", no_network_init, "Hybrid: start each frame from the previous one, not the network");
  sub->add_option("--fill-gap", gap, "Neighbour fill (reported with ground truth): longest interpolated gap, frames")
      ->check(CLI::NonNegativeNumber);
  return [] {
    namespace fs = std::filesystem;
    const fs::path dir = model.empty() ? default_model_dir() : fs::path(model);
    if (!fs::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "ik: no model card here (model.json): pass --model");
    const ModelCard card = ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string());
    Take take = read_take(input, card.config);
    truncate(take, frames);
    if (take.frames == 0) throw Error::in_file(input, "ik: the take has no frame");
    SubjectModel tmpl = subject_from_model_card(dir);
    if (!bones_from.empty()) {
      const Take ref = read_take(bones_from, card.config);
      if (ref.gt_joints.empty())
        throw Error::in_file(bones_from, "ik: --bones-from needs a dataset shard with J_t, J_R and M");
      CalibrationOptions g;
      g.source = CalibrationOptions::Source::GroundTruth;
      tmpl = with_marker_bones(tmpl, calibrate_subject(tmpl, ref, g).marker_bone);
    }

    SubjectModel subject = tmpl;
    double calib_seconds = 0;
    if (calibrate != "template") {
      CalibrationOptions co;
      co.source = calibrate == "gt" ? CalibrationOptions::Source::GroundTruth : CalibrationOptions::Source::Markers;
      co.frames = calib_frames;
      co.solve_frames = calib_solve_frames;
      co.max_iterations = calib_iterations;
      co.scale_sigma = scale_sigma;
      co.offset_sigma_m = offset_sigma_mm / 1000.0;
      if (co.source == CalibrationOptions::Source::GroundTruth && take.gt_joints.empty())
        throw Error::in_file(input, "ik: --calibrate gt needs a dataset shard with J_t, J_R and M");
      const auto t0 = std::chrono::steady_clock::now();
      subject = calibrate_subject(tmpl, take, co);
      calib_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }

    IkOptions io;
    io.loss = loss == "cauchy" ? IkOptions::Loss::Cauchy : loss == "squared" ? IkOptions::Loss::Squared
                                                                             : IkOptions::Loss::Huber;
    io.robust_scale_m = robust_mm / 1000.0;
    io.smoothness_weight = smooth;
    io.pose_prior_weight = prior;
    io.max_iterations = max_iterations;
    io.function_tolerance = tolerance;
    const IkSolver ik(subject, io);
    const int F = take.frames, K = take.markers, J = subject.joints();
    std::vector<Vec3> pos(static_cast<size_t>(F) * K);
    for (size_t i = 0; i < pos.size(); ++i) pos[i] = take.positions[i].cast<double>();
    IkSolution sol;
    Json hybrid_counters;
    std::vector<SolverModel::Output> network;
    if (hybrid) {
      const SolverModel model = SolverModel::load(dir);
      HybridOptions ho;
      ho.ik = io;
      ho.fill_weight = fill_weight;
      ho.network_init = !no_network_init;
      HybridResult h = solve_hybrid(subject, model, F, take.positions, take.visible, ho);
      sol = std::move(h.ik);
      network = std::move(h.network);
      hybrid_counters = h.counters.to_json();
      hybrid_counters["fill_weight"] = fill_weight;
      hybrid_counters["network_init"] = !no_network_init;
    } else {
      sol = ik.solve(F, pos, take.visible);
    }
    Motion motion = sol.motion;
    motion.fps = take.fps;
    write_bvh(out, subject.skeleton, motion);

    Json r{{"input", input},
           {"model", dir.string()},
           {"frames", F},
           {"calibration", Json{{"mode", calibrate}, {"seconds", r4(calib_seconds)}, {"report", subject.report}}},
           {"solve_seconds", r4(sol.seconds)},
           {"frames_per_second", r4(sol.seconds > 0 ? F / sol.seconds : 0.0)},
           {"flagged_frames", sol.flagged_frames},
           {"bone_lengths", Json::object()}};
    for (int j = 1; j < J; ++j) r["bone_lengths"][subject.skeleton.name(j)] = r4(subject.skeleton.offset(j).norm());
    r["subject"] = subject_to_json(subject);
    r["subject"].erase("report");
    double mean_iter = 0, mean_cost = 0;
    for (int f = 0; f < F; ++f) {
      mean_iter += sol.iterations[f];
      mean_cost += sol.cost[f];
    }
    r["mean_iterations"] = r4(mean_iter / F);
    r["mean_cost"] = mean_cost / F;
    Json flags = Json::array();
    for (int f = 0; f < F && flags.size() < 50; ++f)
      if (sol.flagged[f]) flags.push_back(Json{{"frame", f}, {"reason", sol.reasons[f]}});
    r["flags"] = flags;
    if (hybrid) r["hybrid"] = hybrid_counters;

    if (!take.gt_joints.empty()) {
      // Joints, world rotations, markers of frame f (null: skip the frame).
      using FrameOf = std::function<bool(int f, const Vec3*& joints, const Quat*& rotations, const Vec3*& markers)>;
      auto metrics_of = [&](const FrameOf& frame) {
        MetricsAccumulator acc(card.config.parents);
        std::vector<Mat3> rp(J);
        const Vec3 *jp = nullptr, *mp = nullptr;
        const Quat* qp = nullptr;
        for (int f = 0; f < F; ++f) {
          if (!frame(f, jp, qp, mp)) continue;
          for (int j = 0; j < J; ++j) rp[j] = qp[j].toRotationMatrix();
          acc.add_frame(jp, &take.gt_joints[static_cast<size_t>(f) * J], rp.data(),
                        &take.gt_rotations[static_cast<size_t>(f) * J], take.gt_markers.empty() ? nullptr : mp,
                        take.gt_markers.empty() ? nullptr : &take.gt_markers[static_cast<size_t>(f) * K],
                        &take.visible[static_cast<size_t>(f) * K], K);
        }
        return acc.result().to_json();
      };
      r["metrics"] = metrics_of([&](int f, const Vec3*& jp, const Quat*& qp, const Vec3*& mp) {
        jp = &sol.joint_positions[static_cast<size_t>(f) * J];
        qp = &sol.world_rotations[static_cast<size_t>(f) * J];
        mp = &sol.markers_filled[static_cast<size_t>(f) * K];
        return true;
      });
      if (hybrid)  // the network alone, on the frames it solved
        r["network_metrics"] = metrics_of([&](int f, const Vec3*& jp, const Quat*& qp, const Vec3*& mp) {
          if (!network[f].valid) return false;
          jp = network[f].joints.data();
          qp = network[f].joint_rotations.data();
          mp = network[f].markers.data();
          return true;
        });
      // Where the orientation error sits (non-leaf joints, as JOE).
      const auto non_leaf = non_leaf_joints(card.config.parents);
      Json per = Json::object();
      for (int j = 0; j < J; ++j) {
        if (!non_leaf[j]) continue;
        double e = 0;
        for (int f = 0; f < F; ++f)
          e += rotation_error_deg(sol.world_rotations[static_cast<size_t>(f) * J + j].toRotationMatrix(),
                                  take.gt_rotations[static_cast<size_t>(f) * J + j]);
        per[subject.skeleton.name(j)] = r4(e / F);
      }
      r["joe_per_joint_deg"] = per;
      if (!take.gt_markers.empty()) {
        NeighbourFillOptions no;
        no.max_gap_frames = gap;
        const NeighbourFillResult nf = neighbour_fill(subject, F, pos, take.visible, no);
        double sum = 0;
        std::int64_t n = 0, unfilled = 0;
        for (size_t i = 0; i < pos.size(); ++i) {
          if (take.visible[i] && pos[i].allFinite()) continue;
          if (!nf.filled[i]) {
            ++unfilled;
            continue;
          }
          sum += (nf.positions[i] - take.gt_markers[i]).norm();
          ++n;
        }
        r["neighbour_fill"] = Json{{"marker_occluded_cm", n ? r4(100.0 * sum / n) : NAN},
                                   {"occluded_filled", n},
                                   {"occluded_unfilled", unfilled},
                                   {"rules", nf.counts_json()},
                                   {"seconds", r4(nf.seconds)}};
      }
    }
    if (json_out == "-") {
      std::cout << r.dump(2) << "\n";
      return 0;
    }
    // Written before the summary so that nothing printed can lose it.
    if (!json_out.empty()) save_json(json_out, r);
    // A metric without a sample (no occluded marker, say) is null in the JSON.
    fmt::print("ik: {} frames of {} ({} markers), calibration {}\n", F, input, K, calibrate);
    fmt::print("  solve        {:.1f} frames/s, {:.1f} LM iterations per frame, {} flagged frames\n",
               json_number_or_nan(r, "frames_per_second"), json_number_or_nan(r, "mean_iterations"),
               sol.flagged_frames);
    if (r.contains("metrics")) {
      const auto& m = r["metrics"];
      fmt::print("  JPE          {:.3f} cm\n  JOE          {:.3f} deg\n", json_number_or_nan(m, "jpe_cm"),
                 json_number_or_nan(m, "joe_deg"));
      fmt::print("  markers      occluded {:.3f} cm, visible {:.3f} cm\n", json_number_or_nan(m, "marker_occluded_cm"),
                 json_number_or_nan(m, "marker_visible_cm"));
    }
    if (r.contains("network_metrics"))
      fmt::print("  network      JPE {:.3f} cm, JOE {:.3f} deg (the hybrid's guess alone)\n",
                 json_number_or_nan(r["network_metrics"], "jpe_cm"),
                 json_number_or_nan(r["network_metrics"], "joe_deg"));
    if (r.contains("neighbour_fill"))
      fmt::print("  neighbour fill: occluded markers {:.3f} cm ({} filled, {} unfilled)\n",
                 json_number_or_nan(r["neighbour_fill"], "marker_occluded_cm"),
                 r["neighbour_fill"]["occluded_filled"].get<std::int64_t>(),
                 r["neighbour_fill"]["occluded_unfilled"].get<std::int64_t>());
    fmt::print("  wrote        {}{}\n", out, json_out.empty() ? std::string() : ", " + json_out);
    return 0;
  };
}

}  // namespace omc::cli
