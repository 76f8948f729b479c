#pragma once
// The calibrated subject of the optimisation baselines (IK, neighbour fill):
// a skeleton with constant bone lengths, and every marker rigidly attached
// to one bone at a constant offset in that bone's frame. Rest orientation of
// every joint is the identity (skeleton.hpp), so a marker's offset is also
// its rest position minus its bone's rest joint position.
//
// Bone of a marker: the layout lists the joints a marker may ride on
// (MarkerSpec::segments, most likely first); the template takes the first
// one the skeleton has. Ground-truth calibration may re-pick among those
// candidates (the one whose offset varies least over the frames), since the
// synthetic markers are skinned and ride on their dominant skinning joint.
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/skeleton.hpp"

namespace omc {

class MarkerLayout;

struct SubjectModel {
  Skeleton skeleton;
  std::vector<std::string> marker_names;  ///< K, the take's (model's) marker order
  std::vector<int> marker_bone;           ///< K joint indices
  std::vector<Vec3> marker_offsets;       ///< K, in the bone's frame (metres)
  /// K lists of joints the marker may ride on (layout segments found in the
  /// skeleton; marker_bone is one of them). May be empty lists.
  std::vector<std::vector<int>> bone_candidates;
  /// How it was made (source, frames, residuals); free-form, written to JSON.
  Json report = Json::object();

  int markers() const { return static_cast<int>(marker_names.size()); }
  int joints() const { return skeleton.size(); }
  /// Throws omc::Error unless the sizes agree and every bone index is valid.
  void validate() const;
  /// World marker positions for the world pose `pose` (FK output).
  void markers_of_pose(const Pose& pose, std::vector<Vec3>& out) const;
  /// Rest T-pose marker positions (root at the origin).
  std::vector<Vec3> rest_markers() const;
  /// Bone lengths |offset| per joint (0 for the root).
  std::vector<double> bone_lengths() const;
};

/// Candidate bones of each marker from the layout (MarkerSpec::segments in
/// the skeleton, in layout order). Throws omc::Error naming the marker when a
/// name is not in the layout or none of its segments is a skeleton joint.
std::vector<std::vector<int>> layout_bone_candidates(const MarkerLayout& layout, const Skeleton& skeleton,
                                                     const std::vector<std::string>& marker_names);

/// The template subject from rest poses: skeleton offsets rest_joints[j] -
/// rest_joints[parent], marker offsets rest_markers[k] - rest_joints[bone].
/// `rest_joints`, `rest_markers` in one frame (any origin).
SubjectModel subject_from_rest(const std::vector<std::string>& joint_names, const std::vector<int>& parents,
                               const std::vector<Vec3>& rest_joints, const std::vector<std::string>& marker_names,
                               const std::vector<Vec3>& rest_markers, const MarkerLayout& layout);

/// The template subject of a solver model card (models/<name>/model.json:
/// joint_names, parents, marker_names, layout, rest_markers and
/// extra.rest_joints: the mean T-pose of the training bodies). Throws
/// omc::Error naming the card when something is missing.
SubjectModel subject_from_model_card(const std::filesystem::path& model_dir);

/// `s` with marker k moved onto bone `bones[k]`, its offset re-expressed
/// from the rest pose (rest marker - rest joint of the new bone). Used to
/// give a marker-only calibration the layout's bone table learned elsewhere
/// (e.g. the bones ground-truth calibration picks on a training shard).
/// Throws omc::Error when sizes or indices disagree.
SubjectModel with_marker_bones(const SubjectModel& s, const std::vector<int>& bones);

/// JSON: joint_names, parents, offsets, bone_lengths, marker_names,
/// marker_bone (names), marker_offsets, report.
Json subject_to_json(const SubjectModel& s);

}  // namespace omc
