#pragma once
// Subject calibration for the IK baseline: bone lengths and marker offsets
// (in their bone frames) of the subject of one take.
//
// Source::GroundTruth (a dataset shard: J_t, J_R and clean M): bone offset
// j = mean over frames of R_parent^T (p_j - p_parent); marker offset k =
// mean over frames of R_bone^T (m_k - p_bone), with the bone re-picked per
// marker among its layout candidates as the one of least spread (the
// markers are skinned, not rigid). Exact for rigid markers.
//
// Source::Markers (the markers alone of the first `frames` frames, a
// range-of-motion segment): one Ceres problem over
//   - per-bone scales s_j of the template's offsets (bone lengths),
//   - the K marker offsets,
//   - the pose (root translation + local quaternions) of `solve_frames`
//     frames evenly spaced among the calibration frames,
// after scaling the whole template by the median ratio of observed to
// template distances between markers on the same bone (the template may be
// a quarter taller than the subject), with residuals (FK marker - observed)
// / marker_sigma_m under a Huber loss
// (visible markers only), priors (offset - template) / offset_sigma_m and
// (s_j - 1) / scale_sigma (s_j relative to the scaled template), initialised
// at the scaled template and at its IK solution of those frames; then each
// marker's bone is re-picked among its layout candidates as the one its
// observed positions move with best (solved poses) and, when one changed,
// the problem is solved once more. The priors keep the
// parts the markers cannot see (bones without markers, the split between a
// bone's length and a marker's offset along it) at the template. Two gauges
// remain that only the prior fixes (nearest the template): a leaf bone's
// frame (nothing but its own markers sees it) and the twist of a one-child
// bone about the axis to its child. Joint and marker positions do not
// depend on them; a bone's reported world rotation (JOE) does.
#include "openmocap/baselines/subject.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

struct CalibrationOptions {
  enum class Source { GroundTruth, Markers };
  Source source = Source::Markers;
  /// The first `frames` frames of the take are the calibration segment
  /// (0 or more than the take: all of it).
  int frames = 240;
  /// Markers: frames of the segment put into the joint problem (evenly
  /// spaced); the cost grows linearly with it.
  int solve_frames = 40;
  /// Markers: expected marker noise, the unit of the marker residuals.
  double marker_sigma_m = 0.005;
  /// Markers: Huber scale of a marker residual, metres.
  double huber_m = 0.02;
  /// Markers: prior spread of a marker offset around the template's.
  double offset_sigma_m = 0.03;
  /// Markers: prior spread of a bone's scale around 1.
  double scale_sigma = 0.15;
  int max_iterations = 100;
  /// GroundTruth: re-pick each marker's bone among its layout candidates.
  bool choose_bones = true;
};

/// Calibrates a subject starting from `template_subject` (names, parents,
/// bones, template offsets; e.g. subject_from_model_card). The take's
/// markers must be in the template's marker order (read_take with the
/// model's config). Throws omc::Error naming the take when GroundTruth is
/// asked of a take without ground truth, when sizes disagree, or when the
/// segment has no frame with visible markers.
SubjectModel calibrate_subject(const SubjectModel& template_subject, const Take& take,
                               const CalibrationOptions& options = {});

}  // namespace omc
