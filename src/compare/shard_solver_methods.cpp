// Sequence methods that come as ShardSolvers (baselines/shard_methods.hpp:
// the hybrid; baselines/neighbour_fill_net.hpp: neighbour fill + network).
// A ShardSolver reads the shard's M1 / visible, so it is given a copy of the
// shard cut to the window, with the condition's input in M1 / visible
// ((0,0,0) where hidden, the shard convention) and the ground truth kept for
// the subject calibration; nothing after the window can leak into a
// temporal fill. Their subjects come from the window's ground truth (or
// rest pose), which the condition does not change: calibrated once per
// window, reused by the window's other conditions. Neighbour fill also runs
// without a shard (a real take, compare --real-take): its subject is then
// calibrated from the window's markers.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <span>

#include "methods.hpp"
#include "openmocap/baselines/neighbour_fill_net.hpp"
#include "openmocap/baselines/shard_methods.hpp"
#include "openmocap/baselines/subject.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/train/baseline_nets.hpp"
#include "openmocap/train/cpu_runtime.hpp"

namespace omc::compare_detail {
namespace {

template <class T>
void keep_frames(std::vector<T>& v, int F, int W) {
  if (F > 0) v.resize(v.size() / static_cast<size_t>(F) * static_cast<size_t>(W));
}

class ShardSolverMethod final : public CompareMethod {
 public:
  ShardSolverMethod(SolverConfig config, Json info) : config_(std::move(config)), info_(std::move(info)) {}
  ShardSolver solver;
  ShardLog log;
  std::shared_ptr<void> keep;  ///< what `solver` refers to (a model)

  /// For the solver's factory: the subject of the window being solved, from
  /// subjects_ or calibrated (and timed as setup) on the first condition.
  ShardSubjectLookup subject_lookup() {
    return [this](const Shard&, const std::function<SubjectModel()>& calibrate) {
      const auto hit = subjects_.find(key_);
      if (hit != subjects_.end()) {
        ++reuses_;
        return hit->second;
      }
      const auto t0 = std::chrono::steady_clock::now();
      SubjectModel subject = calibrate();
      setup_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++calibrations_;
      subjects_.emplace(key_, subject);
      return subject;
    };
  }

  const SolverConfig& config() const override { return config_; }
  void solve(const MethodInput& in, std::vector<SolverModel::Output>& out) override {
    const Shard s = condition_shard(in);
    std::vector<int> frames(static_cast<size_t>(in.frames));
    for (int f = 0; f < in.frames; ++f) frames[f] = f;
    key_ = window_key(in);
    setup_ = 0;
    solver(s, frames, out);
    calls_++;
  }
  double last_solve_setup_seconds() const override { return setup_; }
  Json info() const override {
    Json j = info_;
    j["calls"] = calls_;
    j["calibrations"] = calibrations_;
    j["calibration_reuses"] = reuses_;
    if (!log.shards.empty()) j["last_call"] = log.shards.back();
    return j;
  }

 private:
  SolverConfig config_;
  Json info_;
  WindowKey key_;
  std::map<WindowKey, SubjectModel> subjects_;
  double setup_ = 0;
  int calls_ = 0, calibrations_ = 0, reuses_ = 0;
};

/// neighbour-fill: with a shard, the card's ShardSolver (subject by the
/// card's fill options, once per window); without one (a real take), the
/// subject calibrated in prepare from the window's markers (the card's
/// ground-truth or rest subject needs the shard), then the same fill and
/// network.
class NeighbourFillMethod final : public CompareMethod {
 public:
  NeighbourFillMethod(std::filesystem::path dir, std::shared_ptr<NeighbourFillModel> model,
                      const MethodSettings& settings)
      : dir_(std::move(dir)), model_(std::move(model)),
        shard_(model_->nets.config,
               Json{{"arch", "neighbour-fill"}, {"model", dir_.string()}, {"fill", model_->options.to_json()}}) {
    shard_.solver = neighbour_fill_net_shard_solver(model_->nets, model_->options, &shard_.log, shard_.subject_lookup());
    calib_.source = CalibrationOptions::Source::Markers;
    calib_.frames = settings.calib_frames;
    calib_.solve_frames = settings.calib_solve_frames;
  }

  const SolverConfig& config() const override { return model_->nets.config; }

  void prepare(const MethodInput& in) override {
    if (in.shard) return shard_.prepare(in);
    if (!template_) template_ = subject_from_model_card(dir_);
    subject_ = calibrate_subject(*template_, take_from_input(in), calib_);
    ++marker_calibrations_;
    subject_window_ = window_key(in);
  }

  void solve(const MethodInput& in, std::vector<SolverModel::Output>& out) override {
    if (in.shard) {
      shard_solved_ = true;
      return shard_.solve(in, out);
    }
    if (!subject_ || subject_window_ != window_key(in))
      throw Error::in_file(in.shard_file, "compare: neighbour-fill without a shard: prepare the window first");
    const size_t n = static_cast<size_t>(in.frames) * in.markers;
    std::vector<Vec3> pos(n);
    for (size_t i = 0; i < n; ++i) pos[i] = in.positions[i].cast<double>();
    const NeighbourFillResult fr = neighbour_fill(*subject_, in.frames, pos,
                                                  std::span<const std::uint8_t>(in.visible, n), model_->options.fill);
    std::vector<Vec3f> m(n);
    for (size_t i = 0; i < n; ++i) m[i] = fr.filled[i] ? fr.positions[i].cast<float>() : Vec3f(NAN, NAN, NAN);
    train::solve_frames(model_->nets, m.data(), fr.filled.data(), in.frames, out);
    // Scored on the frames with an observed marker, as with a shard.
    for (int f = 0; f < in.frames; ++f) {
      int seen = 0;
      for (int k = 0; k < in.markers; ++k) seen += in.visible[static_cast<size_t>(f) * in.markers + k] ? 1 : 0;
      out[f].num_visible = seen;
      if (seen == 0) out[f].valid = false;
    }
    rules_ = fr.counts_json();
  }

  double last_solve_setup_seconds() const override { return shard_.last_solve_setup_seconds(); }

  Json info() const override {
    if (shard_solved_ || marker_calibrations_ == 0) return shard_.info();
    return Json{{"arch", "neighbour-fill"},          {"model", dir_.string()},
                {"subject", "markers (real take)"},  {"calib_frames", calib_.frames},
                {"calibrations", marker_calibrations_}, {"fill", model_->options.to_json()},
                {"fill_rules", rules_}};
  }

 private:
  std::filesystem::path dir_;
  std::shared_ptr<NeighbourFillModel> model_;
  ShardSolverMethod shard_;
  // Without a shard:
  CalibrationOptions calib_;
  std::optional<SubjectModel> template_, subject_;
  WindowKey subject_window_;
  int marker_calibrations_ = 0;
  bool shard_solved_ = false;
  Json rules_ = Json::object();
};

}  // namespace

Take take_from_input(const MethodInput& in) {
  Take t;
  t.source = in.shard_file;
  t.fps = in.fps;
  t.frames = in.frames;
  t.markers = in.markers;
  const size_t n = static_cast<size_t>(in.frames) * in.markers;
  t.positions.assign(in.positions, in.positions + n);
  t.visible.assign(in.visible, in.visible + n);
  return t;
}

Shard condition_shard(const MethodInput& in) {
  if (!in.shard) throw Error("compare: a sequence method needs the window's shard");
  if (in.first_frame != 0) throw Error("compare: windows start at frame 0");
  Shard s = *in.shard;
  const int F = s.frames, W = in.frames;
  for (auto* v : {&s.M1, &s.M, &s.J_t, &s.J_R, &s.J_local, &s.root_t}) keep_frames(*v, F, W);
  for (auto* v : {&s.visible, &s.ray_occluded, &s.shifted, &s.cameras}) keep_frames(*v, F, W);
  s.frames = W;
  const size_t n = static_cast<size_t>(W) * in.markers;
  for (size_t i = 0; i < n; ++i) {
    const bool ok = in.visible[i] && in.positions[i].allFinite();
    s.visible[i] = ok ? 1 : 0;
    for (int a = 0; a < 3; ++a) s.M1[3 * i + a] = ok ? in.positions[i][a] : 0.f;
  }
  if (s.meta.is_object()) s.meta["file"] = in.shard_file;
  s.check(in.shard_file);
  return s;
}

std::unique_ptr<CompareMethod> make_hybrid(const MethodSpec& spec, const MethodSettings& settings) {
  const auto dir = model_folder(spec, settings, true);
  auto model = std::make_shared<SolverModel>(SolverModel::load(dir));
  ShardSubjectOptions so;
  so.source = SubjectSource::GroundTruth;
  so.calibration.frames = settings.calib_frames;
  HybridOptions ho;
  ho.ik.max_iterations = settings.ik_iterations;
  auto m = std::make_unique<ShardSolverMethod>(
      model->config(), Json{{"model", dir.string()}, {"subject", "gt"}, {"calib_frames", settings.calib_frames},
                            {"fill_weight", ho.fill_weight}, {"ik_max_iterations", ho.ik.max_iterations}});
  m->solver = hybrid_shard_solver(*model, so, ho, &m->log, m->subject_lookup());
  m->keep = model;
  return m;
}

std::unique_ptr<CompareMethod> make_neighbour_fill(const MethodSpec& spec, const MethodSettings& settings) {
  const auto dir = model_folder(spec, settings, false);
  train::configure_cpu_runtime({.threads = 1, .tune_heap = false});  // speed is reported per thread
  auto model = std::make_shared<NeighbourFillModel>(load_neighbour_fill_model(dir));
  model->nets.train(false);
  return std::make_unique<NeighbourFillMethod>(dir, std::move(model), settings);
}

}  // namespace omc::compare_detail
