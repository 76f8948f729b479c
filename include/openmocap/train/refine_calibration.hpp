#pragma once
// Calibration of the segment refinement (solver/segment_refine.hpp) on
// dataset shards: which joints the solved segment points fix better than the
// rotation net does, and with which prior weight. `openmocap
// refine-calibrate` runs it and stores the result in the model card.
#include <filesystem>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/solver/segment_refine.hpp"
#include "openmocap/solver/solver_model.hpp"

namespace omc {

struct RefineCalibrationOptions {
  /// Split to calibrate on: the validation split, so that the test split
  /// stays unseen.
  std::string split = "val";
  /// Candidate prior weights (SegmentRefineConfig::prior_weights).
  std::vector<double> prior_weights = {0.0, 0.03, 0.1, 0.3, 1.0};
  /// Evenly spaced frames per shard (0: every frame).
  int max_frames_per_shard = 0;
  /// A joint is fixed when its local rotation stays within this angle of the
  /// identity in every frame of the split (the CMU hip and clavicle joints).
  double fixed_tolerance_deg = 0.5;
  /// A joint is refined only when its mean error (with its followers') falls
  /// by at least this much.
  double min_gain_deg = 0.05;
  /// The rotation pass the refinement is calibrated on (SolveOptions::
  /// mirror_rotation): the one the model will be solved with.
  MirrorRotation mirror_rotation = MirrorRotation::card;
  bool progress = true;
};

struct RefineCalibration {
  SegmentRefineConfig config;
  /// {"split", "shards", "frames", "fixed_joints", "joe_network_deg",
  /// "joe_refined_deg", "joints": [{"joint", "followers", "network_deg",
  /// "weights": [{"prior_weight", "deg"}], "chosen" (weight or null),
  /// "refined_deg"}]}: per joint the mean geodesic error (deg) over the
  /// joint and its followers.
  Json report;
};

/// Solves every frame of the split once (the card's refinement off) and
/// scores each joint's refinement for every candidate weight against the
/// shards' world rotations. Throws omc::Error when the split has no shard or
/// the model card has no extra.rest_joints.
RefineCalibration calibrate_segment_refine(const SolverModel& model, const std::vector<std::filesystem::path>& data,
                                           const RefineCalibrationOptions& options = {});

/// A few lines for the terminal from the report.
std::string refine_calibration_text(const Json& report);

}  // namespace omc
