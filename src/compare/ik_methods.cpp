// IK methods of `openmocap compare` (src/baselines): the subject is
// calibrated per window (from the ground truth: once per window, it does not
// depend on the condition; from the markers: per window and condition, from
// the input the method is given), then every frame is solved in order.
#include <fmt/format.h>

#include <map>

#include "methods.hpp"
#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/baselines/shard_methods.hpp"
#include "openmocap/baselines/subject.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc::compare_detail {
namespace {

/// The window as a Take: the condition's markers, and the shard's ground
/// truth only when `with_truth` (ik-gt's calibration; ik-markers sees the
/// markers alone).
Take window_take(const MethodInput& in, bool with_truth) {
  if (!in.shard) return take_from_input(in);  // a real take (compare --real-take): the markers alone
  Take t = take_from_shard(condition_shard(in), in.shard_file);
  if (!with_truth) {
    t.gt_joints.clear();
    t.gt_rotations.clear();
    t.gt_markers.clear();
  }
  return t;
}

class IkMethod final : public CompareMethod {
 public:
  IkMethod(CalibrationOptions::Source source, const std::filesystem::path& dir, const MethodSettings& settings)
      : source_(source), dir_(dir) {
    card_ = ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string());
    template_ = subject_from_model_card(dir);
    calib_.source = source;
    calib_.frames = settings.calib_frames;
    calib_.solve_frames = settings.calib_solve_frames;
    ik_.max_iterations = settings.ik_iterations;
  }

  const SolverConfig& config() const override { return card_.config; }

  void prepare(const MethodInput& in) override {
    const bool gt = source_ == CalibrationOptions::Source::GroundTruth;
    if (gt) {
      if (!in.shard) throw Error::in_file(in.shard_file, "compare: ik-gt needs the shard's ground truth");
      const auto hit = gt_cache_.find(window_key(in));
      if (hit != gt_cache_.end()) {
        subject_ = hit->second;
        return;
      }
    }
    subject_ = calibrate_subject(template_, window_take(in, gt), calib_);
    ++calibrations_;
    if (gt) gt_cache_[window_key(in)] = subject_;
  }

  void solve(const MethodInput& in, std::vector<SolverModel::Output>& out) override {
    const IkSolver ik(subject_, ik_);
    const int F = in.frames, K = in.markers, J = subject_.joints();
    std::vector<Vec3> pos(static_cast<size_t>(F) * K);
    for (size_t i = 0; i < pos.size(); ++i) pos[i] = in.positions[i].cast<double>();
    const IkSolution sol = ik.solve(F, pos, std::span<const std::uint8_t>(in.visible, pos.size()));
    out.assign(static_cast<size_t>(F), SolverModel::Output{});
    for (int f = 0; f < F; ++f) {
      auto& o = out[f];
      const size_t j0 = static_cast<size_t>(f) * J, k0 = static_cast<size_t>(f) * K;
      o.joints.assign(sol.joint_positions.begin() + j0, sol.joint_positions.begin() + j0 + J);
      o.joint_rotations.assign(sol.world_rotations.begin() + j0, sol.world_rotations.begin() + j0 + J);
      o.markers.assign(sol.markers_filled.begin() + k0, sol.markers_filled.begin() + k0 + K);
      o.num_visible = 0;
      for (int k = 0; k < K; ++k) o.num_visible += in.visible[k0 + k] && pos[k0 + k].allFinite() ? 1 : 0;
      o.valid = true;
    }
    flagged_ += sol.flagged_frames;
  }

  Json info() const override {
    return Json{{"template", dir_.string()},
                {"calibration", source_ == CalibrationOptions::Source::GroundTruth ? "gt" : "markers"},
                {"calib_frames", calib_.frames},
                {"calib_solve_frames", calib_.solve_frames},
                {"ik_max_iterations", ik_.max_iterations},
                {"calibrations", calibrations_},
                {"flagged_frames", flagged_}};
  }

 private:
  CalibrationOptions::Source source_;
  std::filesystem::path dir_;
  ModelCard card_;
  SubjectModel template_, subject_;
  CalibrationOptions calib_;
  IkOptions ik_;
  std::map<WindowKey, SubjectModel> gt_cache_;
  int calibrations_ = 0;
  std::int64_t flagged_ = 0;
};

}  // namespace

std::unique_ptr<CompareMethod> make_ik(CalibrationOptions::Source source, const MethodSpec& spec,
                                       const MethodSettings& settings) {
  return std::make_unique<IkMethod>(source, model_folder(spec, settings, true), settings);
}

}  // namespace omc::compare_detail
