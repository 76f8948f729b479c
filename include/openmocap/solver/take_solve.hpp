#pragma once
// Solving a whole take with the Eigen SolverModel (no libtorch): read the
// input (npz shard or marker npz, C3D), map its labels onto the model's
// marker layout, solve every frame, and turn the result into a skeleton +
// motion for BVH (offsets from the model's rest joints, bone lengths from
// the solved joints, local rotations from the solved world rotations) and
// into JSON / npz data. See docs/FORMATS.md "## Solver outputs".
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/io/marker_sequence.hpp"
#include "openmocap/markers/label_map.hpp"
#include "openmocap/skeleton/motion.hpp"
#include "openmocap/skeleton/skeleton.hpp"
#include "openmocap/solver/solver_model.hpp"

namespace omc {

/// models/default of this checkout: $OPENMOCAP_MODEL when set, else
/// assets_dir()/../models/default.
std::filesystem::path default_model_dir();

// Label mapping (strip_subject_prefix, LabelMap, map_labels) lives in the
// markers module: markers/label_map.hpp.

struct TakeReadOptions {
  /// At least this fraction of the model's markers must be found among the
  /// input labels, else the take has a layout the model was not trained on
  /// (omc::Error listing the missing and the extra labels). Missing markers
  /// of an accepted take count as occluded in every frame.
  double min_matched_fraction = 0.5;
  /// A user label map (--label-map); its layout must be the model's.
  const LabelMapFile* label_map = nullptr;
  /// Refuse a take whose labels fit another shipped layout better than the
  /// model's ("no model for layout sfu53"): a partial match would solve it
  /// with the wrong marker set. Off when a label map is given.
  bool check_layout = true;
};

/// A take in the model's marker order.
struct Take {
  std::string source;   ///< the input path
  std::string format;   ///< "npz", "c3d", "trc" or "sfu"
  std::string units = "m";      ///< unit the reader took the file's numbers to be in (now metres)
  std::string up_axis = "unknown";  ///< up axis the file states (the reader may have rotated it to Z)
  double fps = 120.0;
  int frames = 0, markers = 0;
  std::vector<Vec3f> positions;        ///< frames * markers, NaN where missing
  std::vector<std::uint8_t> visible;   ///< frames * markers, 0 missing (or non-finite)
  LabelMap labels;
  std::vector<std::string> input_labels;  ///< the file's labels (indices of labels.input_of_model)
  /// Ground truth when the input is a dataset shard with J_t / J_R / M of
  /// the model's joints and markers (else empty).
  std::vector<Vec3> gt_joints;     ///< frames * J
  std::vector<Mat3> gt_rotations;  ///< frames * J
  std::vector<Vec3> gt_markers;    ///< frames * K
};

/// A MarkerSequence (any reader) in the model's order.
Take take_from_sequence(const MarkerSequence& seq, const SolverConfig& config, const std::string& source,
                        const TakeReadOptions& options = {});
/// .npz: keys M1 (occluded = 0,0,0) or M, with optional visible (F,K) and
/// marker_names (K; without it K must equal the model's and the order is
/// assumed the model's), fps; a dataset shard's J_t, J_R become ground truth.
/// .c3d: read_c3d_markers (metres, axes as stored); .txt: SFU text
/// (read_sfu_text: metres, Z up); .trc: read_trc. Throws omc::Error naming the file.
Take read_take(const std::filesystem::path& path, const SolverConfig& config, const TakeReadOptions& options = {});

struct TakeSolution {
  int frames = 0, markers = 0, joints = 0;
  double fps = 120.0;
  std::vector<Vec3> joint_positions;  ///< frames * J, world
  std::vector<Quat> joint_rotations;  ///< frames * J, world (joint frame to world)
  std::vector<Vec3> marker_positions; ///< frames * K, filled and corrected
  std::vector<std::uint8_t> valid;    ///< frames: 0 = no usable marker (not solved)
  std::vector<int> num_visible;       ///< frames: usable input markers
  int invalid_frames = 0;
  double seconds = 0;                 ///< solve time
  bool mirror_average = false;        ///< solved with SolveOptions::mirror_average
  bool mirror_rotation = false;       ///< the rotation net also ran on the mirror image
  bool segment_refine = false;        ///< the card's segment refinement ran
};

/// Every frame, in batches of `batch` (SolverModel::solve_batch with `options`).
TakeSolution solve_take(const SolverModel& model, const Take& take, int batch = 256,
                        const SolveOptions& options = {});

/// The model's rest joints (model card extra.rest_joints, J x 3). Throws
/// omc::Error when the card has none.
std::vector<Vec3> model_rest_joints(const SolverModel& model);

/// Skeleton of the solved subject: joint names and parents of the model;
/// offset directions from the model's rest joints, lengths = median over
/// the valid frames of the solved bone lengths (the rest length when no
/// frame is valid).
Skeleton solved_skeleton(const SolverModel& model, const TakeSolution& solution);
/// Root translation = solved root joint, local rotations from the world
/// rotations (local_from_world). An invalid frame repeats the previous valid
/// one (leading invalid frames the first valid one). Throws omc::Error when
/// no frame is valid.
Motion solved_motion(const Skeleton& skeleton, const TakeSolution& solution);

/// Metrics against the take's ground truth (empty object when it has none):
/// jpe_cm, joe_deg, marker_occluded_cm, marker_visible_cm, frames.
Json solution_metrics(const SolverModel& model, const Take& take, const TakeSolution& solution);

/// JSON data: format, source, model, fps, frames, joint_names, parents,
/// marker_names, joints [F][J][3], rotations [F][J][4] (w, x, y, z, world),
/// markers [F][K][3] (filled and corrected), input_markers [F][K][3] (the input,
/// null where missing), valid [F], num_visible [F], flagged_frames (invalid),
/// labels {missing, extra}, input_visible_fraction, metrics (when ground truth).
Json solution_json(const SolverModel& model, const Take& take, const TakeSolution& solution);
/// npz data: J_t (F,J,3), J_R (F,J,3,3), J_quat (F,J,4), M_filled (F,K,3),
/// visible (F,K) input, valid (F,), joint_names, marker_names, parents, fps.
NpzArchive solution_npz(const SolverModel& model, const Take& take, const TakeSolution& solution);

}  // namespace omc
