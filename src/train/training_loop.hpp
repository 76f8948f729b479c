#pragma once
// The one training loop of `openmocap train` (src/train/trainer.cpp) and
// what varies per architecture. The loop owns the data (loading, the shard
// transform hook, occlusion-weighted sampling, augmentation), AdamW with
// warm-up + cosine, the time budget, validation, log.csv and the exports; an
// ArchStrategy owns the networks, one step's forward + loss, the validation
// solver, the model files and (the solver only) resumable checkpoints.
// Private to the train module.
#include <torch/torch.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/train/evaluation.hpp"
#include "openmocap/train/trainer.hpp"

namespace omc::train {

/// One step's batch, every position centred on the input's robust centre.
struct StepBatch {
  torch::Tensor markers;       ///< [B,K,3] input, 0 where not visible
  torch::Tensor visible;       ///< [B,K] float 0/1
  torch::Tensor gt_markers;    ///< [B,K,3] clean markers
  torch::Tensor gt_joints;     ///< [B,J,3]
  torch::Tensor gt_rotations;  ///< [B,J,3,3] world orientation
  torch::Tensor w_occ, w_shift, w_clean;  ///< [B,K] 1 where occluded / visible shifted / visible clean
};

/// Loss of one step; the parts (cm, deg) are the columns of log.csv.
struct StepLoss {
  torch::Tensor total;
  double m_occ = 0, m_shift = 0, m_clean = 0, joints = 0, rot_deg = 0;
};

/// What the loop knows of the data before any network exists.
struct DataSummary {
  std::string layout_name;
  std::vector<std::string> marker_names, joint_names;
  std::vector<int> parents;
  std::vector<Vec3> mean_rest_markers;  ///< K: each training body centred on its marker median, averaged
};

class ArchStrategy {
 public:
  virtual ~ArchStrategy() = default;
  virtual const SolverConfig& config() const = 0;
  /// Modules the optimiser updates (any other module is frozen).
  virtual std::vector<torch::nn::Module*> trainable() = 0;
  /// Training mode of the networks (frozen ones stay in eval mode).
  virtual void set_train(bool on) = 0;
  virtual StepLoss step(const StepBatch& batch) = 0;
  /// A solver of raw frames with the weights as they are now; `card` is the
  /// card the export would get.
  virtual BatchSolver validation_solver(const ModelCard& card) = 0;
  virtual void save_model(const std::filesystem::path& dir, const ModelCard& card) const = 0;
  /// Architecture-specific card.extra entries (arch, stage, loss, ...).
  virtual Json card_extra() const = 0;
  /// The progress bar's and the log's name of what is trained.
  virtual std::string label() const = 0;
  /// Networks and trainability are known: the loop may resume this one from
  /// <out>/state.json + checkpoints (it adds the optimizer state itself).
  virtual bool resumable() const { return false; }
  virtual void save_checkpoint(const std::filesystem::path& /*out*/) const {}
  /// Every parameter of the networks (the card's parameter count).
  virtual std::vector<torch::Tensor> all_parameters() const = 0;
};

/// A fresh SolverConfig from the options (width, depth, ...) and the data
/// (layout, mean rest markers, skeleton). Throws omc::Error when the shards'
/// marker names are not the layout's.
SolverConfig fresh_config(const TrainOptions& o, const DataSummary& d);
/// The rotation-net inputs `o` asks for (rotation_relative, rotation_joint_markers;
/// the joint markers imply the relative inputs), anchors from `layout`.
void set_rotation_inputs(SolverConfig& config, const TrainOptions& o, const MarkerLayout& layout);

/// Option checks of the learned baselines (no --resume, stage both, sizes,
/// the neighbour-fill transform); run before any data is loaded.
void check_baseline_options(const TrainOptions& o);
/// The learned baselines (baseline_training.cpp): fresh networks or --init.
std::unique_ptr<ArchStrategy> make_baseline_strategy(const TrainOptions& o, const DataSummary& d);

}  // namespace omc::train
