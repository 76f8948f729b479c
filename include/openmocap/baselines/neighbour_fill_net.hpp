#pragma once
// Neighbour-fill solver, the whole LocalMoCap / RoMo family (issue 5 item
// 2): the rigid-body + temporal fill of neighbour_fill.hpp completes the
// markers of a whole shard, then a per-frame network maps the completed
// markers to joints and rotations with no joint<->marker attention (arch
// "neighbour-fill": the denoiser's residual MLP, train/baseline_nets.hpp).
//
// The fill needs each shard's segment rest offsets: its subject
// (shard_methods.hpp ShardSubjectOptions; default GroundTruth: the offsets
// and bones ground-truth calibration finds on the shard's own first 240
// frames of J_t / J_R / M; Rest: the shard's rest pose; Markers: from its
// markers alone, 10-30 s a shard). Training and evaluation use the same
// options, stored in the card (extra.shard_transform).
//
// The network's input after the fill: M1 = the completed position where the
// fill placed one, visible = observed or filled (what stays unfilled is
// occluded for the network). Training therefore weights its marker loss by
// the filled visibility (an unfilled marker is the "occluded" term, a filled
// one is a clean visible one of weight w_vis); evaluation scores against the
// shard's own visibility, like every method.
//
// Everything here needs libtorch (the network); without it the header
// declares nothing.
#if OPENMOCAP_HAVE_TORCH
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/baselines/neighbour_fill.hpp"
#include "openmocap/baselines/shard_methods.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/train/baseline_nets.hpp"
#include "openmocap/train/evaluation.hpp"
#include "openmocap/train/trainer.hpp"

namespace omc {

struct NeighbourFillNetOptions {
  SubjectSource subject = SubjectSource::GroundTruth;
  int calibration_frames = 240;  ///< GroundTruth / Markers: the first N frames (0: all)
  NeighbourFillOptions fill;
  /// {"subject", "calibration_frames", "max_gap_frames", "interpolation",
  /// "rigid", "two_marker_previous", "max_rigid_rms_m", "hold"}.
  Json to_json() const;
  /// Missing keys keep the defaults; throws omc::Error for bad values.
  static NeighbourFillNetOptions from_json(const Json& j);
};

/// The builtin layout whose marker names are exactly `names` (omc::Error
/// naming `where` when none is).
std::string layout_of_markers(const std::vector<std::string>& names, const std::string& where);

/// The shard's markers, completed: M1 / visible become the fill's positions
/// and filled flags (dataset shard convention: (0,0,0) where still unfilled).
/// Returns the fill (rules, counts). `name` names the shard in errors. The
/// subject through `lookup` when one is given (shard_methods.hpp).
NeighbourFillResult fill_shard(Shard& shard, const NeighbourFillNetOptions& options, const std::string& name,
                               const ShardSubjectLookup& lookup = {});

/// Sets o.shard_transform (fill_shard) and o.shard_transform_info for
/// `openmocap train --arch neighbour-fill`.
void set_neighbour_fill_transform(TrainOptions& o, const NeighbourFillNetOptions& options);

/// Fill the shard (all frames up to the last requested one), then run the
/// network on the requested frames. `nets` must outlive the solver. Output
/// `valid` follows the shard's own visibility (shard_methods.hpp); the
/// subject through `lookup` when one is given.
ShardSolver neighbour_fill_net_shard_solver(train::ArchNets& nets, const NeighbourFillNetOptions& options,
                                            ShardLog* log = nullptr, ShardSubjectLookup lookup = {});

/// A neighbour-fill model folder: its networks and its card's fill options
/// (for neighbour_fill_net_shard_solver). Throws omc::Error naming the card
/// for another arch or bad fill options.
struct NeighbourFillModel {
  train::ArchNets nets;
  NeighbourFillNetOptions options;
};
NeighbourFillModel load_neighbour_fill_model(const std::filesystem::path& dir);

/// evaluate_datasets of a neighbour-fill model folder (its card's fill
/// options); "arch": "neighbour-fill" in the JSON.
Json evaluate_neighbour_fill_model(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& data,
                                   const EvalOptions& options);
/// Any model folder: evaluate_neighbour_fill_model for a neighbour-fill
/// card, else evaluate_model_dir (train/baseline_training.hpp).
Json evaluate_any_model(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& data,
                        const EvalOptions& options);

}  // namespace omc
#endif
