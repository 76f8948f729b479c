#pragma once
// `openmocap train`: the solver networks (PositionNet -> Kabsch alignment ->
// RotationNet) learn from dataset shards (openmocap synth). No torch in this
// header; the implementation is src/train/trainer.cpp.
//
// Stages: "position" (L_P = L_Mocc + L_Mshift + 2 L_J + w_vis L_Mvis, cm),
// "rotation" (the position net frozen; per-joint Frobenius error of the
// Gram-Schmidt 6D output against the aligned true rotation), "both" (one
// pass: L_P + w_rot L_R, the rotation net fed the detached, aligned position
// outputs — every sample trains both nets).
//
// Optimiser: AdamW, linear warm-up, cosine decay to min_lr_ratio * lr. The
// schedule's progress is step / total steps when `epochs` is given, else
// elapsed training time / time budget. An epoch is `epoch_steps` steps; after
// each one the trainer validates (Eigen SolverModel on a fixed subset of
// the val split: JPE, JOE, marker errors), appends a row to <out>/log.csv,
// writes <out>/checkpoint.pt + <out>/state.json atomically, and exports
// <out>/model (model.npz + model.json, the card with the best-so-far
// validation JPE as well as the last).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"

namespace omc {

struct Shard;

/// A change to a shard's network input (M1, visible) made once at load time;
/// `file` names the shard in errors. It must keep names and sizes.
using ShardTransform = std::function<void(Shard& shard, const std::string& file)>;

struct TrainOptions {
  std::vector<std::filesystem::path> data;  ///< dataset folders (manifest.json each)
  /// Sampling weight of each `data` folder: its frames' OcclusionSampler
  /// weights are multiplied by it (empty: 1 for every folder; else one
  /// finite value > 0 per folder). E.g. weight the folders of captured poses
  /// up against the pose-jittered ones, which outnumber them 13 to 1
  /// (docs/RESULTS.md "The rotation net on real poses only").
  std::vector<double> data_weights;
  std::filesystem::path out;                ///< checkpoint, state, log.csv, model/
  std::string stage = "both";               ///< position | rotation | both
  bool resume = false;                      ///< continue from <out>/checkpoint.pt
  /// Start from these weights (a model folder; e.g. the rotation stage from
  /// a position-stage model, or fine-tuning models/default).
  std::filesystem::path init;
  /// With `init`: a fresh rotation net of `rot_depth` blocks (and
  /// `use_joint_tokens`, `rotation_relative`) instead of the init's, the position net still
  /// loaded; e.g. a deeper rotation net on a trained, frozen position net.
  bool fresh_rotation = false;
  /// With `init`: this many attention blocks appended to each net the stage
  /// trains (position: the position net, rotation: the rotation net, both:
  /// both), starting as the identity (train::load_grown_model), so a trained
  /// model gains capacity without starting again from scratch.
  int grow_blocks = 0;

  /// openmocap (the solver) | denoiser | no-chain | coupled |
  /// neighbour-fill: the learned baselines and ablations
  /// (train/baseline_nets.hpp), trained by the same loop with the same data,
  /// sampling, augmentation and optimiser; recorded in the card as
  /// extra.arch.
  std::string arch = "openmocap";
  /// Applied to every train and val shard after loading (train shards after
  /// the occlusion sampler has read their visibility, so every architecture
  /// samples the same frames). The module train cannot depend on baselines:
  /// --arch neighbour-fill needs it set (baselines/neighbour_fill_net.hpp
  /// makes it: the markers completed by neighbour_fill).
  ShardTransform shard_transform;
  /// What shard_transform does, stored in the card as extra.shard_transform
  /// (neighbour-fill: the fill options and calibration, read back by eval).
  Json shard_transform_info = Json();
  int dense_width = 512;    ///< denoiser: width of the residual dense blocks
  int dense_blocks = 4;     ///< denoiser: residual blocks
  bool dense_layer_norm = false;  ///< denoiser: LayerNorm in each block
  int head_hidden = 256;    ///< no-chain: hidden width of the joint MLP head

  // Architecture (SolverConfig).
  int width = 96, depth = 4, heads = 4, rot_depth = 3, mlp_ratio = 2;
  bool use_joint_tokens = true;
  /// SolverConfig::rotation_relative (marker anchors from the data's layout);
  /// with `init`, applies only to a fresh rotation net (fresh_rotation).
  bool rotation_relative = false;
  /// SolverConfig::rotation_joint_markers (implies rotation_relative); with
  /// `init`, likewise only for a fresh rotation net.
  bool rotation_joint_markers = false;
  /// SolverConfig::keep_visible_m; negative: 0 for a fresh model, the init's
  /// value with `init` (and the checkpoint's on resume, always).
  double keep_visible_m = -1.0;

  // Optimisation.
  int batch = 256;
  int epoch_steps = 200;       ///< steps per epoch
  int epochs = 0;              ///< 0: until the time budget (then it must be given)
  double lr = 1e-3;
  double weight_decay = 0.01;
  int warmup_steps = 300;
  double min_lr_ratio = 0.02;
  double grad_clip = 1.0;      ///< max global grad norm (0: off)
  double time_budget_min = 0;  ///< stop gracefully and save (0: none)
  double w_vis = 0.25;         ///< weight of the clean visible marker term
  double w_rot = 1.0;          ///< weight of the rotation loss in stage both
  /// Residual dropout in the rotation net's blocks while training (0: off).
  /// Training-only (pass it again on --resume); the rotation net memorises
  /// the training motions' hand rotations (docs/RESULTS.md), which this
  /// counters.
  double rot_dropout = 0.0;
  std::uint64_t seed = 0;
  int threads = 0;             ///< torch intra-op and OpenBLAS threads (0: keep their defaults)

  // Data.
  double occlusion_alpha = 9;  ///< OcclusionSampler w = 1 + alpha * o
  bool augment = true;         ///< random rotation about Z + translation
  double translate_m = 1.0;    ///< +- range of the random horizontal translation
  bool mirror = true;          ///< mirrored samples (left/right swapped), p = 0.5
  int val_frames = 1500;       ///< fixed val subset per epoch (0: the whole split)
  std::int64_t max_train_frames = 0;  ///< cap on loaded train frames (0: all)
  bool progress = true;
  std::string command;         ///< for the model card
};

struct TrainSummary {
  std::int64_t steps = 0, samples = 0;
  double seconds = 0;          ///< training time, all sessions
  double frames_per_second = 0;  ///< this session
  Json val = Json::object();   ///< last validation metrics
  Json best_val = Json::object();
  std::filesystem::path model_dir;
  bool stopped_by_budget = false;
  std::string text() const;
};

/// Throws omc::Error for bad options or data (no train shard, layouts that
/// disagree between shards, a checkpoint of another architecture ...).
TrainSummary run_training(const TrainOptions& options);

/// True when this build has libtorch (train is available).
bool training_available();

}  // namespace omc
