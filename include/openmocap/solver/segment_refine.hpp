#pragma once
// Segment refinement: after the rotation net, a joint's world rotation is
// re-fitted to the solved positions of its own rigid segment against the
// model's mean T-pose of the same points (orthogonal Procrustes about the
// solved joint), with the network's rotation as a prior.
//
// Why: the position net fixes the points of a segment (its child joints and
// the markers riding on it) better than the rotation net fixes its
// orientation; on the pelvis, legs and feet the exact fit of clean markers
// is at 1-2.5 deg where the rotation net is at 7-13 deg (docs/RESULTS.md
// "What the markers determine"). On short or marker-less segments it is the
// other way round, so each joint's prior weight, or no refinement, is chosen
// on validation data (train/refine_calibration.hpp) and stored in the model
// card ("segment_refine", docs/FORMATS.md).
//
// A joint whose local rotation never moves in the training data (the CMU
// hip and clavicle joints) is "fixed": its points join its parent's segment
// (the hip joints then fix the pelvis) and its rotation follows the parent's.
#include <map>
#include <span>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"

namespace omc {

struct SolverConfig;

/// The model card's "segment_refine" entry. Empty (no joint) in cards that
/// predate it: the solver then returns the rotation net's rotations.
struct SegmentRefineConfig {
  /// Refined joints and their prior weights w: the network's rotation counts
  /// as w times the segment's T-pose inertia sum |t|^2 (w = 0: the points
  /// alone; large w: the network's rotation).
  std::map<std::string, double> prior_weights;
  /// Joints whose local rotation is the identity throughout the data the
  /// refinement was calibrated on.
  std::vector<std::string> fixed_joints;

  bool empty() const { return prior_weights.empty(); }
  Json to_json() const;
  /// `file` names the card in errors (a negative or non-finite weight, a
  /// non-object).
  static SegmentRefineConfig from_json(const Json& j, const std::string& file = "model.json");
};

class SegmentRefiner {
 public:
  SegmentRefiner() = default;
  /// `rest_joints`: the J mean T-pose joints in the frame of
  /// config.rest_markers (the card's extra.rest_joints). Markers join a
  /// segment through config.marker_anchors (none when it is empty). Throws
  /// omc::Error naming a joint of `refine` that the skeleton lacks, a
  /// refined joint with no point off the joint, or a size mismatch.
  SegmentRefiner(const SolverConfig& config, std::span<const Vec3> rest_joints, const SegmentRefineConfig& refine);

  bool empty() const { return active_.empty(); }
  /// Replaces the world rotations of the refined joints, and of the fixed
  /// joints that follow them, by the refined ones. joints: J solved world
  /// positions, markers: K solved (filled) world markers.
  void refine(std::span<const Vec3> joints, std::span<const Vec3> markers, std::span<Quat> world) const;

  /// Calibration entry points: whether joint j has a segment (a point off the
  /// joint), and j's refined rotation for an explicit prior weight.
  bool has_segment(int j) const { return segments_.at(static_cast<size_t>(j)).inertia > 0.0; }
  Quat refine_joint(int j, double prior_weight, std::span<const Vec3> joints, std::span<const Vec3> markers,
                    const Quat& network) const;
  /// The fixed joints whose rotation follows j's (through chains of fixed joints).
  const std::vector<int>& followers(int j) const { return segments_.at(static_cast<size_t>(j)).followers; }

 private:
  struct Segment {
    std::vector<int> joint_points, marker_points;
    std::vector<Vec3> joint_rest, marker_rest;  ///< T-pose offsets from the joint
    double inertia = 0.0;                       ///< sum |t|^2 of all the points
    std::vector<int> followers;
  };
  std::vector<Segment> segments_;                ///< J; empty segments for fixed joints
  std::vector<std::pair<int, double>> active_;   ///< refined joints and their weights
};

}  // namespace omc
