#pragma once
// Canonical joint names are those of the cmu_mb rig / CMU MotionBuilder BVH
// (Hips, LHipJoint, LeftUpLeg, ..., LeftHandFinger1, LThumb). Other sources
// name the same joints differently, and some names collide between schemes
// (3dsMax "LeftShoulder" is the upper arm, MotionBuilder "LeftShoulder" the
// clavicle), so names are mapped per naming scheme, detected from the whole
// list, never one name at a time.
#include <span>
#include <string>
#include <vector>

namespace omc {

enum class JointNaming {
  Canonical,    ///< cmu_mb / MotionBuilder-friendly (LeftHandFinger1 or LeftHandIndex1)
  Asf,          ///< CMU ASF bone names (root, lfemur, ltibia, ...)
  CmuMax,       ///< cgspeed 3dsMax-friendly BVH (LeftHip, LeftKnee, Chest2, LFingers, ...)
  Daz,          ///< cgspeed Daz-friendly BVH (hip, abdomen, lThigh, ...)
  Unknown,
};

/// The 31 canonical CMU joint names in cmu_mb order.
const std::vector<std::string>& canonical_cmu_joints();

/// Guesses the naming scheme from a skeleton's joint names.
JointNaming detect_joint_naming(std::span<const std::string> names);
const char* to_string(JointNaming naming);

/// Maps every name to its canonical CMU name; names with no canonical
/// counterpart (Daz fingers, eyes) are returned unchanged.
std::vector<std::string> canonical_joint_names(std::span<const std::string> names);

}  // namespace omc
