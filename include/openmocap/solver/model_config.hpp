#pragma once
// Solver model configuration (the architecture part of the model card) and
// model files: <dir>/model.npz (one float32 array per libtorch parameter,
// named by its parameter path, e.g. "position.blocks.0.qkv.weight") and
// <dir>/model.json (the model card). See docs/FORMATS.md "Solver model files".
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/solver/segment_refine.hpp"

namespace omc {

class MarkerLayout;

/// Architecture of the two networks plus what the solver needs around them
/// (marker and joint names, parents, reference markers for alignment).
/// Defaults are the paper-sized model; tests use tiny widths.
struct SolverConfig {
  int width = 128;       ///< token width W (divisible by heads)
  int depth = 4;         ///< pre-norm attention blocks of the position net
  int heads = 4;         ///< attention heads (both nets)
  int mlp_ratio = 2;     ///< block MLP hidden width = mlp_ratio * width
  int rot_depth = 3;     ///< pre-norm attention blocks of the rotation net
  /// Rotation net: the aligned predicted joints are embedded into the joint
  /// tokens (on); off: the joint tokens are learned queries only.
  bool use_joint_tokens = true;
  /// Position net: a visible marker's output is its input plus the head's
  /// offset (on); an occluded marker's output is the head alone.
  bool marker_residual = true;
  /// Rotation net: tokens also read the vectors that fix a segment's
  /// orientation (marker minus its anchor joint; joint minus its parent, each
  /// child minus the joint; solver/rotation_features.hpp). Off in cards that
  /// predate it.
  bool rotation_relative = false;
  /// Rotation net, with rotation_relative: a joint token also reads the
  /// vectors from the joint to the markers anchored on it (marker_anchors).
  /// The pelvis needs them: the CMU root's children start at the root, so its
  /// child vectors are zero and only its waist markers fix its orientation.
  /// Off in cards that predate it.
  bool rotation_joint_markers = false;
  /// Position net output: a visible marker that the net moves by less than
  /// this (metres) is taken as unshifted and output exactly as observed,
  /// and the rotation net reads it so. The net's correction of a clean
  /// marker is noise of a few cm; the shift noise it must undo is larger.
  /// 0 (off) in cards that predate it.
  double keep_visible_m = 0.0;

  std::string layout;                     ///< marker layout name ("cmu41")
  std::vector<std::string> marker_names;  ///< K
  std::vector<std::string> joint_names;   ///< J
  std::vector<int> parents;               ///< J, -1 for the root
  std::vector<int> reference_indices;     ///< markers used for alignment (>= 3)
  /// K mean T-pose markers of the training bodies, centred (per-axis median
  /// of the K markers at the origin). The alignment target is
  /// rest_markers[reference_indices].
  std::vector<Vec3> rest_markers;
  /// K: the joint each marker rides on (its layout's first `segments` entry),
  /// for rotation_relative; empty otherwise.
  std::vector<int> marker_anchors;

  int num_markers() const { return static_cast<int>(marker_names.size()); }
  int num_joints() const { return static_cast<int>(joint_names.size()); }
  std::vector<Vec3> reference_markers() const;
  /// Throws omc::Error when sizes disagree or an index is out of range.
  void validate() const;

  /// Fills layout name, marker names and reference indices from `layout`,
  /// and stores `rest_markers` (K, any frame) centred on their per-axis median.
  void set_layout(const MarkerLayout& layout, const std::vector<Vec3>& rest_markers);
  /// Turns rotation_relative on and fills marker_anchors from `layout` (its
  /// markers must be marker_names, in order; joint_names must be set).
  /// Throws omc::Error naming a marker whose segment is not a joint.
  void set_relative_rotation_inputs(const MarkerLayout& layout);

  Json to_json() const;
  /// `file` names the card in errors.
  static SolverConfig from_json(const Json& j, const std::string& file = "model.json");
};

/// The model card: the architecture plus how the weights were made.
struct ModelCard {
  SolverConfig config;
  Json data = Json::object();     ///< data sets / shards / sample counts
  std::string command;            ///< command line that trained the model
  double training_time_s = 0.0;
  Json metrics = Json::object();  ///< e.g. {"val": {"jpe_cm": .., "joe_deg": ..}}
  Json extra = Json::object();    ///< anything else (optimizer, steps, seed)
  /// Card key "segment_refine" (solver/segment_refine.hpp), written by
  /// `openmocap refine-calibrate`; empty (absent) in older cards.
  SegmentRefineConfig segment_refine;
  /// Card key "mirror_rotation": solve with SolveOptions::mirror_rotation
  /// unless told otherwise (written by `openmocap refine-calibrate
  /// --mirror-rotation on --write-card`); false (absent) in older cards.
  bool mirror_rotation = false;

  Json to_json() const;
  static ModelCard from_json(const Json& j, const std::string& file = "model.json");
};

/// The card's extra.rest_joints (J mean T-pose joints in the frame of
/// config.rest_markers). Throws omc::Error naming `file` when it is missing,
/// has the wrong size or a non-finite value.
std::vector<Vec3> card_rest_joints(const ModelCard& card, const std::string& file = "model.json");

/// Paths of the two files in a model directory.
std::filesystem::path model_weights_path(const std::filesystem::path& dir);  ///< dir/model.npz
std::filesystem::path model_card_path(const std::filesystem::path& dir);     ///< dir/model.json

/// Writes dir/model.npz (weights plus "rest_markers" and "reference_indices")
/// and dir/model.json; creates dir.
void write_model_files(const std::filesystem::path& dir, const ModelCard& card,
                       const NpzArchive& weights);
/// Reads both files; throws omc::Error naming the file when one is missing or bad.
struct ModelFiles {
  ModelCard card;
  NpzArchive weights;
};
ModelFiles read_model_files(const std::filesystem::path& dir);

}  // namespace omc
