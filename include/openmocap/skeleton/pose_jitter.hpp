#pragma once
// Pose jitter: new poses from a captured motion, for training data.
//
// Why: the CMU corpus gives ~40 training takes, and a solver trained on them
// learns those takes' poses (docs/RESULTS.md: the rotation net is at 5.4 deg
// on training motions and 9.3 deg on unseen ones). Turning every moving joint
// by a smooth random offset gives poses no take contains while keeping the
// take's timing, contacts roughly, and frame-to-frame smoothness (what the
// temporal baselines and the gap statistics rely on).
//
// Each moving joint j gets a local offset exp(v_j(t)), v_j an axis-angle
// vector whose three components are independent sums of `components`
// sinusoids of random period in [min_period_s, max_period_s] and random
// phase, scaled so that each component's standard deviation over time is
// amplitude_deg. The new local rotation is q_j(t) * exp(v_j(t)): the joint's
// own frame turns, so its whole subtree follows.
#include <cstdint>

#include "openmocap/skeleton/motion.hpp"

namespace omc {

struct PoseJitterOptions {
  /// Standard deviation of each axis-angle component of the offset, degrees
  /// (0: off, the motion is returned unchanged).
  double amplitude_deg = 0.0;
  /// Range of the sinusoids' periods, seconds. 1-4 s: slower than a step,
  /// so the offset bends a pose rather than adding tremor.
  double min_period_s = 1.0;
  double max_period_s = 4.0;
  /// Sinusoids per component (more: closer to a Gaussian process).
  int components = 3;
  /// A joint whose local rotation stays within this angle of its first
  /// frame's throughout the motion is not moving (the CMU hip and clavicle
  /// joints) and is left as it is: what the data fixes stays fixed.
  double moving_threshold_deg = 0.5;
  /// The root joint's rotation (the body's heading and tilt) is left alone
  /// unless this is set: training already turns samples about the vertical.
  bool jitter_root = false;
  std::uint64_t seed = 0;
};

/// `motion` with every moving joint's local rotation offset as described
/// above; root positions unchanged. The same motion and options give the
/// same result.
/// Throws omc::Error for a negative or non-finite amplitude, a period range
/// that is not 0 < min <= max, components < 1, or fps <= 0 when jittering.
Motion jitter_pose(const Motion& motion, const PoseJitterOptions& options);

}  // namespace omc
