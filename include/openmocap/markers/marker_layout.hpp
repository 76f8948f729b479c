#pragma once
// A marker layout (cmu41, sfu53, ...): the marker names in order, where
// each marker sits on a body (its anatomical landmark), and the reference
// markers used for alignment. Loaded from JSON (assets/layouts/*.json);
// immutable once built.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "openmocap/core/types.hpp"

namespace omc {

/// Where a marker sits, in the rest T-pose body frame (+X subject's left,
/// -Y front, +Z up). The anchor is the point `t` of the way from joint `at`
/// to joint `toward` (or joint `at` when `toward` is empty), moved by
/// `shift` (metres for a 1.75 m body, scaled with body height). The marker
/// lies on the outermost skin point along the ray from the anchor in
/// direction `dir`, lifted off the skin by the marker's normal offset.
struct MarkerLandmark {
  std::string at;
  std::string toward;
  double t = 0.0;
  Vec3 shift = Vec3::Zero();
  Vec3 dir = Vec3::UnitZ();  ///< unit length
};

struct MarkerSpec {
  std::string name;
  std::string description;
  MarkerLandmark landmark;
  /// Joints whose bone the marker may ride on (the dominant skinning joint
  /// of its skin point must be one of these).
  std::vector<std::string> segments;
  /// The left/right counterpart ("" for markers on the midline).
  std::string mirror;
};

class MarkerLayout {
 public:
  /// Parses a layout JSON file; throws omc::Error naming the file and the
  /// marker or key at fault.
  static MarkerLayout load(const std::filesystem::path& path);
  /// A layout shipped in assets/layouts/<name>.json ("cmu41", "sfu53"), or a
  /// path to a JSON file.
  static MarkerLayout builtin(std::string_view name_or_path);
  /// Names of the layouts shipped in assets/layouts.
  static std::vector<std::string> builtin_names();

  const std::string& name() const { return name_; }
  int size() const { return static_cast<int>(markers_.size()); }
  const MarkerSpec& marker(int i) const { return markers_[i]; }
  const std::vector<MarkerSpec>& markers() const { return markers_; }
  std::vector<std::string> names() const;
  std::optional<int> find(std::string_view name) const;
  /// Indices of the reference markers used for Kabsch alignment.
  const std::vector<int>& reference_indices() const { return reference_; }
  /// Index of each marker's mirror counterpart (itself when on the midline).
  int mirror_index(int i) const;

 private:
  std::string name_;
  std::string description_;
  std::vector<MarkerSpec> markers_;
  std::vector<int> reference_;
};

/// Swaps the side of a canonical CMU joint name: LeftArm <-> RightArm,
/// LHipJoint <-> RHipJoint, LThumb <-> RThumb; midline names unchanged.
std::string mirror_joint_name(const std::string& name);

}  // namespace omc
