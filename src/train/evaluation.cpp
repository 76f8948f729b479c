// Evaluation of a solver model over dataset shards (Eigen SolverModel).
#include "openmocap/train/evaluation.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "openmocap/core/error.hpp"
#include "openmocap/core/json_number.hpp"
#include "openmocap/core/progress.hpp"

namespace omc {

const std::vector<std::string>& sequence_bucket_names() {
  static const std::vector<std::string> n = {"<5%", "5%", "10%", "15%", "20%"};
  return n;
}
const std::vector<std::string>& frame_bucket_names() {
  static const std::vector<std::string> n = {"0-5%", "5-10%", "10-15%", "15-20%", ">=20%"};
  return n;
}

int sequence_bucket(const std::vector<double>& occ) {
  if (occ.empty()) return 0;
  int bucket = 0;
  for (size_t t = 0; t < kOcclusionBuckets.size(); ++t) {
    size_t over = 0;
    for (double o : occ)
      if (o > kOcclusionBuckets[t]) ++over;
    if (2 * over > occ.size()) bucket = static_cast<int>(t) + 1;
  }
  return bucket;
}

int frame_bucket(double o) {
  int b = 0;
  for (size_t t = 0; t < kOcclusionBuckets.size(); ++t)
    if (o >= kOcclusionBuckets[t] - 1e-12) b = static_cast<int>(t) + 1;
  return b;
}

void check_shard_matches_model(const Shard& shard, const SolverConfig& c, const std::string& name) {
  if (shard.marker_names != c.marker_names) {
    std::string detail;
    for (size_t k = 0; k < std::max(shard.marker_names.size(), c.marker_names.size()); ++k) {
      std::string a = k < shard.marker_names.size() ? shard.marker_names[k] : "(none)";
      std::string b = k < c.marker_names.size() ? c.marker_names[k] : "(none)";
      if (a != b) {
        detail = fmt::format("marker {} is {} in the shard, {} in the model", k, a, b);
        break;
      }
    }
    throw Error::in_file(name, "markers differ from the model's layout " + c.layout + ": " + detail);
  }
  if (shard.joint_names != c.joint_names)
    throw Error::in_file(name, fmt::format("joints differ from the model's ({} vs {} joints or other names)",
                                           shard.joint_names.size(), c.joint_names.size()));
}

void shard_frame_truth(const Shard& s, int f, std::vector<Vec3>& joints, std::vector<Mat3>& rotations,
                       std::vector<Vec3>& markers) {
  const int J = s.joints, K = s.markers;
  joints.resize(J);
  rotations.resize(J);
  markers.resize(K);
  for (int j = 0; j < J; ++j) {
    const size_t q = static_cast<size_t>(f) * J + j;
    joints[j] = Vec3(s.J_t[q * 3], s.J_t[q * 3 + 1], s.J_t[q * 3 + 2]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rotations[j](r, c) = s.J_R[q * 9 + r * 3 + c];
  }
  for (int k = 0; k < K; ++k) {
    const size_t q = static_cast<size_t>(f) * K + k;
    markers[k] = Vec3(s.M[q * 3], s.M[q * 3 + 1], s.M[q * 3 + 2]);
  }
}

void shard_solver_input(const Shard& s, const int* frames, int count, std::vector<Vec3f>& markers,
                        std::vector<std::uint8_t>& visible) {
  const int K = s.markers;
  markers.resize(static_cast<size_t>(count) * K);
  visible.resize(static_cast<size_t>(count) * K);
  for (int i = 0; i < count; ++i) {
    const int f = frames[i];
    if (f < 0 || f >= s.frames)
      throw Error(fmt::format("shard_solver_input: frame {} is outside the shard's {} frames", f, s.frames));
    for (int k = 0; k < K; ++k) {
      const size_t src = static_cast<size_t>(f) * K + k, dst = static_cast<size_t>(i) * K + k;
      visible[dst] = s.visible[src];
      markers[dst] = visible[dst] ? Vec3f(s.M1[src * 3], s.M1[src * 3 + 1], s.M1[src * 3 + 2])
                                  : Vec3f(NAN, NAN, NAN);
    }
  }
}

namespace {

/// Per-joint sums: position error (cm) and rotation error (deg).
struct PerJoint {
  std::vector<double> pos, rot;
  std::int64_t frames = 0;
};

std::vector<int> all_frames_if_empty(const Shard& s, const std::vector<int>& frames_in) {
  std::vector<int> frames = frames_in;
  if (frames.empty())
    for (int f = 0; f < s.frames; ++f) frames.push_back(f);
  return frames;
}

/// Adds out[i] (the solution of frames[i]) to the accumulators.
std::int64_t accumulate(const Shard& s, const std::vector<int>& frames, const SolverModel::Output* out,
                        MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                        std::int64_t* skipped, PerJoint* pj) {
  const int K = s.markers, J = s.joints;
  std::vector<Vec3> jg(J), mg(K);
  std::vector<Mat3> rp(J), rg(J);
  std::int64_t added = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const int f = frames[i];
    const auto& o = out[i];
    if (!o.valid) {
      if (skipped) ++*skipped;
      continue;
    }
    shard_frame_truth(s, f, jg, rg, mg);
    for (int j = 0; j < J; ++j) rp[j] = o.joint_rotations[j].toRotationMatrix();
    const std::uint8_t* v = &s.visible[static_cast<size_t>(f) * K];
    if (pj) {
      pj->pos.resize(J, 0.0);
      pj->rot.resize(J, 0.0);
      for (int j = 0; j < J; ++j) {
        pj->pos[j] += 100.0 * (o.joints[j] - jg[j]).norm();
        pj->rot[j] += rotation_error_deg(rp[j], rg[j]);
      }
      ++pj->frames;
    }
    all.add_frame(o.joints.data(), jg.data(), rp.data(), rg.data(), o.markers.data(), mg.data(), v, K);
    if (frame_buckets) {
      int hidden = 0;
      for (int k = 0; k < K; ++k) hidden += v[k] ? 0 : 1;
      (*frame_buckets)[frame_bucket(static_cast<double>(hidden) / K)].add_frame(
          o.joints.data(), jg.data(), rp.data(), rg.data(), o.markers.data(), mg.data(), v, K);
    }
    ++added;
  }
  return added;
}

/// Metrics of a shard's frames, whatever solves them.
using FrameEvaluator = std::function<std::int64_t(const Shard&, const std::vector<int>&, MetricsAccumulator&,
                                                  std::vector<MetricsAccumulator>*, std::int64_t*, PerJoint*)>;

std::int64_t eval_frames(const BatchSolver& solve, const Shard& s, const std::vector<int>& frames_in,
                         MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                         std::int64_t* skipped, int batch, PerJoint* pj) {
  const std::vector<int> frames = all_frames_if_empty(s, frames_in);
  batch = std::max(1, batch);
  std::vector<SolverModel::Output> out;
  std::vector<Vec3f> m;
  std::vector<std::uint8_t> vis;
  std::int64_t added = 0;
  for (size_t b0 = 0; b0 < frames.size(); b0 += batch) {
    const int n = static_cast<int>(std::min<size_t>(batch, frames.size() - b0));
    shard_solver_input(s, frames.data() + b0, n, m, vis);
    solve(m.data(), vis.data(), n, out);
    const std::vector<int> part(frames.begin() + b0, frames.begin() + b0 + n);
    added += accumulate(s, part, out.data(), all, frame_buckets, skipped, pj);
  }
  return added;
}

std::int64_t eval_sequence(const ShardSolver& solve, const Shard& s, const std::vector<int>& frames_in,
                           MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                           std::int64_t* skipped, PerJoint* pj) {
  const std::vector<int> frames = all_frames_if_empty(s, frames_in);
  std::vector<SolverModel::Output> out;
  solve(s, frames, out);
  if (out.size() != frames.size())
    throw Error(fmt::format("eval: a shard solver returned {} outputs for {} frames", out.size(), frames.size()));
  return accumulate(s, frames, out.data(), all, frame_buckets, skipped, pj);
}

Json evaluate_with(const SolverConfig& c, const FrameEvaluator& evaluate,
                   const std::vector<std::filesystem::path>& data, const EvalOptions& options);

/// The Eigen solver as a BatchSolver (one workspace per call site).
BatchSolver model_solver(const SolverModel& model, const SolveOptions& o = {}) {
  auto ws = std::make_shared<SolverModel::Workspace>();
  return [&model, ws, o](const Vec3f* m, const std::uint8_t* v, int n, std::vector<SolverModel::Output>& out) {
    model.solve_batch(m, v, n, out, *ws, o);
  };
}

}  // namespace

std::int64_t evaluate_shard_frames(const BatchSolver& solver, const Shard& s, const std::vector<int>& frames,
                                   MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                                   std::int64_t* skipped, int batch) {
  return eval_frames(solver, s, frames, all, frame_buckets, skipped, batch, nullptr);
}

std::int64_t evaluate_shard_frames(const ShardSolver& solver, const Shard& s, const std::vector<int>& frames,
                                   MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                                   std::int64_t* skipped) {
  return eval_sequence(solver, s, frames, all, frame_buckets, skipped, nullptr);
}

std::int64_t evaluate_shard_frames(const SolverModel& model, const Shard& s, const std::vector<int>& frames,
                                   MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                                   std::int64_t* skipped, int batch) {
  return eval_frames(model_solver(model), s, frames, all, frame_buckets, skipped, batch, nullptr);
}

Json evaluate_datasets(const SolverModel& model, const std::vector<std::filesystem::path>& data,
                       const EvalOptions& options) {
  SolveOptions so;
  so.mirror_average = options.mirror_average;
  so.mirror_rotation = options.mirror_rotation;
  so.segment_refine = options.segment_refine;
  Json r = evaluate_datasets(model.config(), model_solver(model, so), data, options);
  r["mirror_average"] = options.mirror_average;
  r["mirror_rotation"] = model.mirrors_rotation(so);
  r["segment_refine"] = options.segment_refine && !model.segment_refiner().empty();
  return r;
}

Json evaluate_datasets(const SolverConfig& c, const BatchSolver& solver, const std::vector<std::filesystem::path>& data,
                       const EvalOptions& options) {
  return evaluate_with(
      c,
      [&](const Shard& s, const std::vector<int>& f, MetricsAccumulator& acc, std::vector<MetricsAccumulator>* b,
          std::int64_t* sk, PerJoint* pj) { return eval_frames(solver, s, f, acc, b, sk, options.batch, pj); },
      data, options);
}

Json evaluate_datasets(const SolverConfig& c, const ShardSolver& solver, const std::vector<std::filesystem::path>& data,
                       const EvalOptions& options) {
  return evaluate_with(
      c,
      [&](const Shard& s, const std::vector<int>& f, MetricsAccumulator& acc, std::vector<MetricsAccumulator>* b,
          std::int64_t* sk, PerJoint* pj) { return eval_sequence(solver, s, f, acc, b, sk, pj); },
      data, options);
}

namespace {
Json evaluate_with(const SolverConfig& c, const FrameEvaluator& evaluate,
                   const std::vector<std::filesystem::path>& data, const EvalOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  struct Item {
    const ShardReader* reader;
    int index;
  };
  std::vector<std::unique_ptr<ShardReader>> readers;
  std::vector<Item> items;
  for (const auto& d : data) {
    readers.push_back(std::make_unique<ShardReader>(d));
    const auto& r = *readers.back();
    std::vector<int> idx;
    if (options.split == "all") {
      for (int i = 0; i < r.size(); ++i) idx.push_back(i);
    } else {
      idx = r.split(options.split);
    }
    for (int i : idx)
      if (r.exists(i)) items.push_back({&r, i});
  }
  if (items.empty()) throw Error("eval: no shard of split '" + options.split + "' in the given data folders");

  const int nb = static_cast<int>(sequence_bucket_names().size());
  MetricsAccumulator all(c.parents);
  std::vector<MetricsAccumulator> seq(nb, MetricsAccumulator(c.parents)), frm(nb, MetricsAccumulator(c.parents));
  std::vector<int> seq_count(nb, 0);
  std::int64_t skipped = 0, samples = 0, hidden = 0;
  PerJoint pj;
  Json per_shard = Json::array();
  ProgressOptions po;
  po.label = "eval";
  po.unit = "shards";
  std::unique_ptr<ProgressBar> bar;
  if (options.progress) bar = std::make_unique<ProgressBar>(static_cast<std::int64_t>(items.size()), po);
  for (const auto& it : items) {
    const auto& e = it.reader->entries()[it.index];
    const std::string name = (it.reader->dir() / e.file).string();
    Shard s = it.reader->load(it.index);
    check_shard_matches_model(s, c, name);
    std::vector<int> frames;
    if (options.max_frames_per_shard > 0 && s.frames > options.max_frames_per_shard) {
      for (int i = 0; i < options.max_frames_per_shard; ++i)
        frames.push_back(static_cast<int>(static_cast<std::int64_t>(i) * s.frames / options.max_frames_per_shard));
    }
    const auto occ = s.frame_occluded_fraction();
    const int b = sequence_bucket(occ);
    MetricsAccumulator one(c.parents);
    std::int64_t sk = 0;
    evaluate(s, frames, one, &frm, &sk, &pj);
    skipped += sk;
    all.merge(one);
    seq[b].merge(one);
    ++seq_count[b];
    for (auto v : s.visible) hidden += v ? 0 : 1;
    samples += static_cast<std::int64_t>(s.visible.size());
    Json j = one.result().to_json();
    j["file"] = e.file;
    j["split"] = e.split;
    j["bucket"] = sequence_bucket_names()[b];
    j["occluded_fraction"] = s.occluded_fraction();
    j["skipped_frames"] = sk;
    per_shard.push_back(j);
    if (bar) bar->advance();
  }
  if (bar) bar->finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Json out = all.result().to_json();
  out["split"] = options.split;
  out["shards"] = static_cast<int>(items.size());
  out["skipped_frames"] = skipped;
  out["occluded_fraction"] = samples ? static_cast<double>(hidden) / samples : 0.0;
  out["seconds"] = seconds;
  out["frames_per_second"] = seconds > 0 ? out["frames"].get<double>() / seconds : 0.0;
  Json sb = Json::array(), fb = Json::array();
  for (int b = 0; b < nb; ++b) {
    Json j = seq[b].result().to_json();
    j["name"] = sequence_bucket_names()[b];
    j["min_occluded_fraction"] = b == 0 ? 0.0 : kOcclusionBuckets[b - 1];
    j["sequences"] = seq_count[b];
    sb.push_back(j);
    Json k = frm[b].result().to_json();
    k["name"] = frame_bucket_names()[b];
    fb.push_back(k);
  }
  out["buckets"] = Json{{"rule", "sequence: highest t in {5,10,15,20}% such that more than half of its frames have "
                                 "more than t of their markers occluded; frame: the frame's occluded fraction"},
                        {"sequence", sb},
                        {"frame", fb}};
  Json joints = Json::array();
  const auto non_leaf = non_leaf_joints(c.parents);
  for (int j = 0; j < c.num_joints() && pj.frames > 0; ++j)
    joints.push_back(Json{{"joint", c.joint_names[j]},
                          {"leaf", !non_leaf[j]},
                          {"jpe_cm", pj.pos[j] / static_cast<double>(pj.frames)},
                          {"rotation_error_deg", pj.rot[j] / static_cast<double>(pj.frames)}});
  out["per_joint"] = joints;
  out["per_shard"] = per_shard;
  return out;
}
}  // namespace

std::string evaluation_text(const Json& r) {
  std::string s;
  s += fmt::format("split {}: {} shards, {} frames ({} skipped: no visible marker), {:.1f} % markers occluded\n",
                   r.value("split", std::string()), r.value("shards", 0), r.value("frames", 0),
                   r.value("skipped_frames", 0), 100.0 * r.value("occluded_fraction", 0.0));
  s += fmt::format("  JPE {} cm   JOE {} deg   marker error: occluded {} cm, visible {} cm\n",
                   format_json_number(r["jpe_cm"]), format_json_number(r["joe_deg"]),
                   format_json_number(r["marker_occluded_cm"]), format_json_number(r["marker_visible_cm"]));
  if (r.contains("buckets")) {
    s += "  sequence buckets (paper):\n";
    for (const auto& b : r["buckets"]["sequence"])
      s += fmt::format("    {:>5}  {:3d} seq {:7d} frames  JPE {:>6} cm  JOE {:>6} deg  occluded markers {:>6} cm\n",
                       b["name"].get<std::string>(), b["sequences"].get<int>(), b["frames"].get<std::int64_t>(),
                       format_json_number(b["jpe_cm"]), format_json_number(b["joe_deg"]),
                       format_json_number(b["marker_occluded_cm"]));
    s += "  frame buckets:\n";
    for (const auto& b : r["buckets"]["frame"])
      s += fmt::format("    {:>6}  {:7d} frames  JPE {:>6} cm  JOE {:>6} deg  occluded markers {:>6} cm\n",
                       b["name"].get<std::string>(), b["frames"].get<std::int64_t>(), format_json_number(b["jpe_cm"]),
                       format_json_number(b["joe_deg"]), format_json_number(b["marker_occluded_cm"]));
  }
  return s;
}

}  // namespace omc
