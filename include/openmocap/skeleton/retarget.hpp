#pragma once
// Retargeting a motion onto a skeleton of other proportions: joints are
// matched by canonical name, local rotations are kept (both skeletons must
// share the rest pose convention: identity rest, CMU T-pose), and the root
// trajectory is scaled by the ratio of leg lengths so feet stay planted.
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

struct RetargetOptions {
  /// Scale root translation by target/source leg length (hip to ankle at
  /// rest). Off: copy the root path unchanged.
  bool scale_root_by_leg_length = true;
};

struct RetargetSummary {
  double root_scale = 1.0;
  int matched_joints = 0;
  std::vector<std::string> unmatched_target_joints;  ///< left at identity
};

/// Leg length (canonical LeftUpLeg -> LeftFoot, or right side) at rest; 0
/// when the skeleton has no legs under canonical names.
double leg_length(const Skeleton& skeleton);

Motion retarget(const Motion& source_motion, const Skeleton& source, const Skeleton& target,
                const RetargetOptions& options = {}, RetargetSummary* summary = nullptr);

}  // namespace omc
