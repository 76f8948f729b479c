#pragma once
// Training and evaluation of the learned baselines / ablations
// (train/baseline_nets.hpp: denoiser, no-chain, coupled). No torch in this
// header. run_training dispatches here when TrainOptions::arch is not
// "openmocap"; `openmocap eval` dispatches on the card's extra.arch.
#include <filesystem>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/train/evaluation.hpp"
#include "openmocap/train/trainer.hpp"

namespace omc {

/// run_training for a baseline arch (the same loop: data loading,
/// occlusion-weighted sampling, augmentation, AdamW + warm-up + cosine,
/// validation, log.csv, exports to <out>/model and <out>/best); one loss for
/// all outputs (L_Mocc + L_Mshift + 2 L_J + w_vis L_Mvis in cm + w_rot *
/// geodesic deg). No --resume and no stages: throws omc::Error for those,
/// for "openmocap", for an unknown arch, and for neighbour-fill without
/// TrainOptions::shard_transform.
TrainSummary run_baseline_training(const TrainOptions& options);

/// Evaluates the model folder `dir` of any architecture (the card's
/// extra.arch): the Eigen SolverModel for "openmocap", libtorch otherwise.
/// Same JSON as evaluate_datasets plus "arch". Throws omc::Error naming the
/// card for an unknown arch and for "neighbour-fill" (its input is filled
/// first: baselines/neighbour_fill_net.hpp evaluates it).
Json evaluate_model_dir(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& data,
                        const EvalOptions& options);

}  // namespace omc
