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

/// Same data loading, occlusion-weighted sampling, augmentation (rotation
/// about Z, translation, mirroring), AdamW + warm-up + cosine schedule,
/// per-epoch validation / log.csv / export to <out>/model and <out>/best as
/// run_training; one loss for all outputs (L_Mocc + L_Mshift + 2 L_J +
/// w_vis L_Mvis in cm + w_rot * geodesic deg). No --resume and no stages:
/// throws omc::Error for those and for an unknown arch.
TrainSummary run_baseline_training(const TrainOptions& options);

/// Evaluates the model folder `dir` of any architecture (the card's
/// extra.arch): the Eigen SolverModel for "openmocap", libtorch otherwise.
/// Same JSON as evaluate_datasets plus "arch". Throws omc::Error naming the
/// card for an unknown arch.
Json evaluate_model_dir(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& data,
                        const EvalOptions& options);

}  // namespace omc
