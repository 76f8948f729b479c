#pragma once
// Retargeting a motion onto a skeleton of other proportions: joints are
// matched by canonical name, local rotations are kept (both skeletons must
// share the rest pose convention: identity rest, CMU T-pose), and the root
// trajectory is scaled by the ratio of leg lengths so feet stay planted.
#include <limits>

#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

struct RetargetOptions {
  /// Scale root translation by target/source leg length (hip to ankle at
  /// rest). Off: copy the root path unchanged.
  bool scale_root_by_leg_length = true;
  /// Height of the target's root above the floor in its rest pose (e.g.
  /// BodyInstance::rest_joints[0].z()). When given, the root path is shifted
  /// vertically so that the feet touch the floor as the source's did: the
  /// low 10th percentile over frames of the lowest foot joint (LeftFoot,
  /// LeftToeBase, RightFoot, RightToeBase) is put at the target's rest height
  /// of that joint. Scaling by leg length alone leaves bodies floating or
  /// sinking by the difference in pelvis drop and ankle height (6-8 cm for
  /// MakeHuman under CMU skeletons). NaN (default): no vertical shift.
  double target_rest_root_height = std::numeric_limits<double>::quiet_NaN();
};

struct RetargetSummary {
  double root_scale = 1.0;
  double ground_shift = 0.0;  ///< metres added to the root height (grounding)
  int matched_joints = 0;
  std::vector<std::string> unmatched_target_joints;  ///< left at identity
};

/// Leg length (canonical LeftUpLeg -> LeftFoot, or right side) at rest; 0
/// when the skeleton has no legs under canonical names.
double leg_length(const Skeleton& skeleton);

Motion retarget(const Motion& source_motion, const Skeleton& source, const Skeleton& target,
                const RetargetOptions& options = {}, RetargetSummary* summary = nullptr);

}  // namespace omc
