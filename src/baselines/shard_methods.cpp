#include "openmocap/baselines/shard_methods.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/markers/marker_layout.hpp"

namespace omc {

SubjectSource subject_source_from_name(const std::string& n) {
  if (n == "rest") return SubjectSource::Rest;
  if (n == "gt") return SubjectSource::GroundTruth;
  if (n == "markers") return SubjectSource::Markers;
  throw Error("subject source must be rest, gt or markers, not '" + n + "'");
}

const char* subject_source_name(SubjectSource s) {
  switch (s) {
    case SubjectSource::Rest: return "rest";
    case SubjectSource::GroundTruth: return "gt";
    case SubjectSource::Markers: return "markers";
  }
  return "?";
}

namespace {

void check_sizes(const Shard& s, const std::string& name) {
  const size_t F = static_cast<size_t>(std::max(s.frames, 0)), K = static_cast<size_t>(s.markers),
               J = static_cast<size_t>(s.joints);
  if (s.M1.size() != F * K * 3 || s.M.size() != F * K * 3 || s.visible.size() != F * K ||
      s.J_t.size() != F * J * 3 || s.J_R.size() != F * J * 9 || s.rest_joints.size() != J * 3 ||
      s.rest_markers.size() != K * 3 || s.marker_names.size() != K || s.joint_names.size() != J ||
      s.parents.size() != J)
    throw Error::in_file(name, "shard arrays disagree with its frames, markers and joints");
}

/// Frames 0..last needed for `frames` (all when empty).
int needed_frames(const Shard& s, const std::vector<int>& frames, const std::string& name) {
  if (frames.empty()) return s.frames;
  int last = -1;
  for (int f : frames) {
    if (f < 0 || f >= s.frames)
      throw Error::in_file(name, "frame " + std::to_string(f) + " out of range (" + std::to_string(s.frames) + " frames)");
    last = std::max(last, f);
  }
  return last + 1;
}

std::vector<Vec3> positions_of(const Take& t) {
  std::vector<Vec3> p(t.positions.size());
  for (size_t i = 0; i < p.size(); ++i) p[i] = t.positions[i].cast<double>();
  return p;
}

void truncate_take(Take& t, int frames) {
  if (frames >= t.frames) return;
  const size_t F = static_cast<size_t>(frames), K = static_cast<size_t>(t.markers);
  const size_t J = t.frames > 0 ? t.gt_joints.size() / static_cast<size_t>(t.frames) : 0;
  t.positions.resize(F * K);
  t.visible.resize(F * K);
  t.gt_markers.resize(F * K);
  t.gt_joints.resize(F * J);
  t.gt_rotations.resize(F * J);
  t.frames = frames;
}

}  // namespace

Take take_from_shard(const Shard& s, const std::string& name) {
  check_sizes(s, name);
  Take t;
  t.source = name;
  t.format = "npz";
  t.fps = s.fps;
  t.frames = s.frames;
  t.markers = s.markers;
  const size_t n = s.visible.size(), nj = static_cast<size_t>(s.frames) * s.joints;
  t.positions.resize(n);
  t.visible.resize(n);
  t.gt_markers.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec3f p(s.M1[i * 3], s.M1[i * 3 + 1], s.M1[i * 3 + 2]);
    const bool ok = s.visible[i] && p.allFinite();
    t.visible[i] = ok ? 1 : 0;
    t.positions[i] = ok ? p : Vec3f(NAN, NAN, NAN);
    t.gt_markers[i] = Vec3(s.M[i * 3], s.M[i * 3 + 1], s.M[i * 3 + 2]);
  }
  t.gt_joints.resize(nj);
  t.gt_rotations.resize(nj);
  for (size_t i = 0; i < nj; ++i) {
    t.gt_joints[i] = Vec3(s.J_t[i * 3], s.J_t[i * 3 + 1], s.J_t[i * 3 + 2]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) t.gt_rotations[i](r, c) = s.J_R[i * 9 + r * 3 + c];
  }
  return t;
}

SubjectModel shard_subject(const Shard& s, const std::string& layout_name, const ShardSubjectOptions& o,
                           const std::string& name) {
  check_sizes(s, name);
  if (o.source == SubjectSource::Markers) {
    if (!o.marker_template) throw Error::in_file(name, "marker calibration needs a template subject");
    CalibrationOptions co = o.calibration;
    co.source = CalibrationOptions::Source::Markers;
    return calibrate_subject(*o.marker_template, take_from_shard(s, name), co);
  }
  std::vector<Vec3> rj(s.joints), rm(s.markers);
  for (int j = 0; j < s.joints; ++j) rj[j] = Vec3(s.rest_joints[3 * j], s.rest_joints[3 * j + 1], s.rest_joints[3 * j + 2]);
  for (int k = 0; k < s.markers; ++k)
    rm[k] = Vec3(s.rest_markers[3 * k], s.rest_markers[3 * k + 1], s.rest_markers[3 * k + 2]);
  const MarkerLayout layout = MarkerLayout::builtin(layout_name);
  SubjectModel rest = subject_from_rest(s.joint_names, std::vector<int>(s.parents.begin(), s.parents.end()), rj,
                                        s.marker_names, rm, layout);
  rest.report = Json{{"source", "rest"}, {"take", name}};
  if (o.source == SubjectSource::Rest) return rest;
  CalibrationOptions co = o.calibration;
  co.source = CalibrationOptions::Source::GroundTruth;
  return calibrate_subject(rest, take_from_shard(s, name), co);
}

void outputs_for_frames(const Shard& s, const std::vector<Vec3>& joints, const std::vector<Quat>& rotations,
                        const std::vector<Vec3>& markers, const std::vector<int>& frames_in,
                        std::vector<SolverModel::Output>& out) {
  const int K = s.markers, J = s.joints;
  std::vector<int> frames = frames_in;
  if (frames.empty())
    for (int f = 0; f < s.frames; ++f) frames.push_back(f);
  out.assign(frames.size(), SolverModel::Output{});
  for (size_t i = 0; i < frames.size(); ++i) {
    const size_t f = static_cast<size_t>(frames[i]);
    if ((f + 1) * J > joints.size() || (f + 1) * J > rotations.size() || (f + 1) * K > markers.size())
      throw Error("sequence outputs: frame " + std::to_string(f) + " was not solved");
    auto& o = out[i];
    o.joints.assign(joints.begin() + f * J, joints.begin() + (f + 1) * J);
    o.joint_rotations.assign(rotations.begin() + f * J, rotations.begin() + (f + 1) * J);
    o.markers.assign(markers.begin() + f * K, markers.begin() + (f + 1) * K);
    o.num_visible = 0;
    for (int k = 0; k < K; ++k) {
      const size_t q = f * K + k;
      o.num_visible += s.visible[q] && std::isfinite(s.M1[q * 3]) && std::isfinite(s.M1[q * 3 + 1]) &&
                               std::isfinite(s.M1[q * 3 + 2])
                           ? 1
                           : 0;
    }
    o.valid = o.num_visible > 0;
  }
}

namespace {

/// The shard's first `needed` frames as a take, and its subject.
struct Prepared {
  Take take;
  SubjectModel subject;
  double calib_seconds = 0;
};
Prepared prepare(const Shard& s, const std::vector<int>& frames, const std::string& layout,
                 const ShardSubjectOptions& so, const ShardSubjectLookup& lookup = {}) {
  const std::string name = s.meta.is_object() ? s.meta.value("file", std::string("shard")) : std::string("shard");
  Prepared p;
  const auto t0 = std::chrono::steady_clock::now();
  const auto calibrate = [&] { return shard_subject(s, layout, so, name); };
  p.subject = lookup ? lookup(s, calibrate) : calibrate();
  p.calib_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  p.take = take_from_shard(s, name);
  truncate_take(p.take, needed_frames(s, frames, name));
  return p;
}

}  // namespace

ShardSolver ik_shard_solver(const std::string& layout, const ShardSubjectOptions& so, const IkOptions& ik,
                            ShardLog* log) {
  return [layout, so, ik, log](const Shard& s, const std::vector<int>& frames, std::vector<SolverModel::Output>& out) {
    const Prepared p = prepare(s, frames, layout, so);
    const IkSolution sol = IkSolver(p.subject, ik).solve(p.take.frames, positions_of(p.take), p.take.visible);
    outputs_for_frames(s, sol.joint_positions, sol.world_rotations, sol.markers_filled, frames, out);
    if (log)
      log->shards.push_back(Json{{"method", "ik"},
                                 {"frames", sol.frames},
                                 {"subject", subject_source_name(so.source)},
                                 {"calibration_seconds", p.calib_seconds},
                                 {"seconds", sol.seconds},
                                 {"flagged_frames", sol.flagged_frames}});
  };
}

ShardSolver hybrid_shard_solver(const SolverModel& model, const ShardSubjectOptions& so, const HybridOptions& ho,
                                ShardLog* log, ShardSubjectLookup lookup) {
  return [&model, so, ho, log, lookup = std::move(lookup)](const Shard& s, const std::vector<int>& frames,
                                                          std::vector<SolverModel::Output>& out) {
    const Prepared p = prepare(s, frames, model.config().layout, so, lookup);
    const HybridResult h = solve_hybrid(p.subject, model, p.take.frames, p.take.positions, p.take.visible, ho);
    outputs_for_frames(s, h.ik.joint_positions, h.ik.world_rotations, h.ik.markers_filled, frames, out);
    if (log) {
      Json j = h.counters.to_json();
      j["method"] = "hybrid";
      j["subject"] = subject_source_name(so.source);
      j["calibration_seconds"] = p.calib_seconds;
      log->shards.push_back(j);
    }
  };
}

}  // namespace omc
