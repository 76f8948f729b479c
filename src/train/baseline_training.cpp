// The learned baselines' part of the training loop (train/baseline_training.hpp):
// their networks, one loss for all outputs, validation through libtorch and
// their model files. The loop itself (data, sampling, augmentation,
// optimiser, log, exports) is run_training's (trainer.cpp), shared with the
// solver through train::ArchStrategy, so every architecture sees the same
// frames.
#include "openmocap/train/baseline_training.hpp"

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/train/baseline_nets.hpp"
#include "training_loop.hpp"

namespace omc {

namespace fs = std::filesystem;

namespace train {
namespace {

BatchSolver arch_solver(ArchNets& nets) {
  return [&nets](const Vec3f* m, const std::uint8_t* v, int n, std::vector<SolverModel::Output>& out) {
    solve_frames(nets, m, v, n, out);
  };
}

class BaselineStrategy : public ArchStrategy {
 public:
  BaselineStrategy(const TrainOptions& o, const DataSummary& d) : o_(o) {
    ArchOptions aopt;
    aopt.dense_width = o.dense_width;
    aopt.dense_blocks = o.dense_blocks;
    aopt.layer_norm = o.dense_layer_norm;
    aopt.head_hidden = o.head_hidden;
    torch::manual_seed(o.seed);
    if (!o.init.empty()) {
      nets_ = load_arch_model(o.init);
      if (nets_.arch != o.arch)
        throw Error::in_file(model_card_path(o.init).string(),
                             "--init model is arch '" + nets_.arch + "', not '" + o.arch + "'");
    } else {
      SolverConfig config = fresh_config(o, d);
      config.validate();
      nets_ = make_arch_nets(o.arch, config, aopt);
    }
  }
  const SolverConfig& config() const override { return nets_.config; }
  std::vector<torch::nn::Module*> trainable() override {
    std::vector<torch::nn::Module*> m;
    for (auto& [prefix, module] : nets_.modules()) m.push_back(module);
    return m;
  }
  void set_train(bool on) override { nets_.train(on); }
  StepLoss step(const StepBatch& b) override {
    auto pred = nets_.forward(b.markers, b.visible);
    const ArchLoss l = arch_loss(pred, b.gt_markers, b.gt_joints, b.gt_rotations, b.w_occ, b.w_shift, b.w_clean,
                                 o_.w_vis, o_.w_rot);
    return StepLoss{l.total, l.m_occ, l.m_shift, l.m_clean, l.joints, l.rot_deg};
  }
  BatchSolver validation_solver(const ModelCard&) override { return arch_solver(nets_); }
  void save_model(const fs::path& dir, const ModelCard& card) const override { save_arch_model(dir, nets_, card); }
  Json card_extra() const override {
    return Json{{"stage", "both"},
                {"loss", Json{{"position", "L_Mocc + L_Mshift + 2 L_J + w_vis L_Mvis (cm)"},
                              {"w_vis", o_.w_vis},
                              {"rotation", "mean geodesic angle (deg) of the world rotations"},
                              {"w_rot", o_.w_rot}}}};
  }
  std::string label() const override { return "arch " + o_.arch; }
  std::vector<torch::Tensor> all_parameters() const override { return nets_.parameters(); }

 private:
  const TrainOptions& o_;
  ArchNets nets_;
};

}  // namespace

void check_baseline_options(const TrainOptions& o) {
  check_arch(o.arch, "train");
  if (o.arch == "openmocap") throw Error("train: arch 'openmocap' is the solver, not a baseline");
  if (o.stage != "both")
    throw Error("train: --arch " + o.arch + " trains all its outputs at once (--stage both), not '" + o.stage + "'");
  if (o.resume) throw Error("train: --resume is not supported for --arch " + o.arch + " (use --init MODEL_DIR)");
  if (o.dense_width <= 0 || o.dense_blocks < 0 || o.head_hidden <= 0)
    throw Error("train: --dense-width and --head-hidden must be positive, --dense-blocks >= 0");
  if (o.arch == "neighbour-fill" && !o.shard_transform)
    throw Error("train: --arch neighbour-fill learns from markers completed by the neighbour fill: "
                "TrainOptions::shard_transform must be set (baselines/neighbour_fill_net.hpp)");
}

std::unique_ptr<ArchStrategy> make_baseline_strategy(const TrainOptions& o, const DataSummary& d) {
  check_baseline_options(o);
  return std::make_unique<BaselineStrategy>(o, d);
}

}  // namespace train

TrainSummary run_baseline_training(const TrainOptions& o) {
  train::check_baseline_options(o);
  return run_training(o);
}

Json evaluate_model_dir(const fs::path& dir, const std::vector<fs::path>& data, const EvalOptions& options) {
  const auto files_card = ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string());
  const std::string arch = train::card_arch(files_card, model_card_path(dir).string());
  Json r;
  if (arch == "openmocap") {
    const SolverModel m = SolverModel::load(dir);
    r = evaluate_datasets(m, data, options);
  } else {
    if (arch == "neighbour-fill")
      throw Error::in_file(model_card_path(dir).string(),
                           "a neighbour-fill model solves markers completed by the neighbour fill: evaluate it "
                           "with evaluate_neighbour_fill_model (baselines/neighbour_fill_net.hpp; `openmocap eval` "
                           "does)");
    if (options.mirror_average || options.mirror_rotation == MirrorRotation::on)
      throw Error::in_file(model_card_path(dir).string(),
                           "mirror averaging is for 'openmocap' models; this is a '" + arch + "' model");
    auto nets = train::load_arch_model(dir);
    r = evaluate_datasets(nets.config, train::arch_solver(nets), data, options);
  }
  r["arch"] = arch;
  return r;
}

}  // namespace omc
