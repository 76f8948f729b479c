#pragma once
// Per-frame inverse kinematics on a calibrated subject (the MoSh++ /
// commercial-solver family), Levenberg-Marquardt in Ceres.
//
// Unknowns of a frame: root translation and one unit quaternion per joint
// (local rotation, Ceres QuaternionManifold). Residuals:
//   - per visible marker: FK(offset on its bone) - observed, metres, under a
//     robust loss (Huber or Cauchy, scale `robust_scale_m`);
//   - optional smoothness: smoothness_weight * (vec part of q_prev^-1 q, ~
//     half the angle in rad) per joint and smoothness_weight * (t - t_prev)
//     for the root, against the previous frame's solution;
//   - optional pose prior: pose_prior_weight * vec(q) towards the rest pose
//     (identity) on every solved joint: it settles what the markers cannot
//     see (the twist of a one-child bone such as LHipJoint or Neck against
//     its child, hands and feet with one or two markers) and costs a
//     well-seen joint almost nothing (default: 1 rad ~ 2 mm).
// A weight w on an angle residual means 1 rad costs like w metres of marker
// error.
//
// Held segments: a joint's rotation moves the markers on its subtree. When
// fewer than min(min_segment_markers, layout markers of the subtree) of those
// are visible, the rotation is held constant at the fallback (the caller's
// initial guess for that frame when given, else the previous frame's
// solution, else the rest pose) and the frame is flagged with the joint
// names; the markers below such a joint are left out of the frame's problem
// (they hang on the stale rotation), and joints left without any residual
// keep the fallback too. Joints with no marker in their subtree at all (fingers, end
// joints) are held at the fallback without a flag. A frame with no visible
// marker repeats the previous solution (or the initial guess) and is
// flagged; frames before the first solvable one repeat it. Never NaN: a
// non-finite observed marker counts as missing.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "openmocap/baselines/subject.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/skeleton/motion.hpp"

namespace omc {

struct IkOptions {
  enum class Loss { Huber, Cauchy, Squared };
  Loss loss = Loss::Huber;
  /// Robust loss scale: marker residuals beyond it count linearly (Huber) or
  /// logarithmically (Cauchy). 1 cm: above skinning non-rigidity (a few mm)
  /// and far below a swapped or shifted marker (several cm).
  double robust_scale_m = 0.01;
  /// LM iterations per frame. 20: on the mh test shards (ground-truth
  /// calibration) JPE is the same at 10, 20 and 50 within 0.04 cm, and a
  /// warm-started frame rarely needs more; the cap bounds the worst frame.
  int max_iterations = 20;
  /// Ceres function tolerance (relative cost decrease that stops LM).
  double function_tolerance = 1e-7;
  double parameter_tolerance = 1e-9;
  /// Start each frame from the previous frame's solution (else from the
  /// cold-start guess: rest pose, root placed and turned by Kabsch).
  bool warm_start = true;
  /// See the file comment; 0 disables the term.
  double smoothness_weight = 0.0;
  double pose_prior_weight = 0.002;
  /// Markers needed on a joint's subtree to solve its rotation.
  int min_segment_markers = 3;
  /// Hold at the rest pose (identity local rotation) every joint whose own
  /// offset is zero and that carries no marker: a zero-length bone (CMU
  /// LHipJoint / RHipJoint) has no segment of its own, and freeing it only
  /// lets its child's joint centre wander.
  bool lock_zero_length_bones = true;
};

/// One frame's pose (the FK input) with the marker offsets of the subject.
struct IkPose {
  std::vector<Quat> local;  ///< J local rotations
  Vec3 root = Vec3::Zero();
};

/// An initial guess per frame (e.g. the network's solution: issue item 6,
/// the hybrid): it seeds LM and is the fallback of held segments. Frames
/// where `valid` is 0 (or `valid` empty: all valid) use the previous frame.
struct IkInitialGuess {
  int frames = 0;
  std::vector<Quat> local_rotations;  ///< frames * J
  std::vector<Vec3> root_positions;   ///< frames
  std::vector<std::uint8_t> valid;    ///< frames, or empty
};

struct IkFrameResult {
  IkPose pose;
  double cost = 0.0;        ///< final Ceres cost (0.5 * sum of robustified squares)
  int iterations = 0;       ///< LM iterations (0 when not solved)
  int visible = 0;          ///< visible markers used
  bool solved = false;      ///< false: the pose is a copy (no visible marker)
  std::vector<int> held;    ///< joints held at the fallback (flagged ones)
  std::string reason;       ///< "" when the frame is not flagged
};

struct IkSolution {
  int frames = 0, joints = 0, markers = 0;
  Motion motion;                          ///< local rotations + root
  std::vector<Vec3> joint_positions;      ///< frames * J world
  std::vector<Quat> world_rotations;      ///< frames * J, joint frame to world
  std::vector<Vec3> markers_filled;       ///< frames * K, FK of every offset
  std::vector<double> cost;               ///< frames
  std::vector<int> iterations;            ///< frames
  std::vector<std::uint8_t> flagged;      ///< frames, 1 when reason is set
  std::vector<std::string> reasons;       ///< frames
  std::vector<int> held_joints;           ///< frames: joints held at the fallback (flagged ones)
  std::vector<std::uint8_t> solved;       ///< frames: 0 = no usable marker, the pose was repeated
  int flagged_frames = 0;
  double seconds = 0.0;                   ///< solve time (wall)
  /// frames, reasons and indices of the flagged frames.
  Json flags_json() const;
};

class IkSolver {
 public:
  /// Throws omc::Error when the subject is inconsistent.
  IkSolver(SubjectModel subject, IkOptions options = {});
  const SubjectModel& subject() const { return subject_; }
  const IkOptions& options() const { return options_; }

  /// One frame: `observed` (K), `visible` (K; 0 or non-finite = missing).
  /// `start` seeds LM; `fallback` is what held joints keep (may be the same);
  /// `previous` is the smoothness target (null: none). With no visible
  /// marker the result is `fallback`, solved = false. `weights`: K marker
  /// weights (see the file comment) or empty (all 1).
  IkFrameResult solve_frame(std::span<const Vec3> observed, std::span<const std::uint8_t> visible,
                            const IkPose& start, const IkPose& fallback, const IkPose* previous,
                            std::span<const double> weights = {}) const;

  /// Cold-start guess of one frame: rest pose, root rotation and
  /// translation from Kabsch of the visible markers' rest positions on the
  /// root and spine (all visible ones when fewer than 3 there). Rest pose at
  /// the origin when nothing is visible.
  IkPose cold_start(std::span<const Vec3> observed, std::span<const std::uint8_t> visible) const;

  /// Every frame in order (warm-started per options). `positions`, `visible`
  /// are frames * K; `guess` may be null; `weights` frames * K or empty.
  IkSolution solve(int frames, std::span<const Vec3> positions, std::span<const std::uint8_t> visible,
                   const IkInitialGuess* guess = nullptr, std::span<const double> weights = {}) const;

  /// Rest pose (identity rotations, root at the origin).
  IkPose rest_pose() const;

 private:
  SubjectModel subject_;
  IkOptions options_;
  std::vector<std::vector<int>> chain_;     ///< K: joints root..bone
  std::vector<int> layout_subtree_count_;   ///< J: markers on the subtree
  std::vector<std::vector<int>> subtree_markers_;  ///< J: marker indices
  std::vector<int> torso_markers_;          ///< cold start
  std::vector<std::uint8_t> locked_;        ///< J: held at identity
};

}  // namespace omc
