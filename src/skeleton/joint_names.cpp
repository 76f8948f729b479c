#include "openmocap/skeleton/joint_names.hpp"

#include <algorithm>
#include <unordered_map>

namespace omc {
namespace {

using Map = std::unordered_map<std::string, std::string>;

const Map& asf_map() {
  static const Map m = {
      {"root", "Hips"},          {"lhipjoint", "LHipJoint"},   {"lfemur", "LeftUpLeg"},
      {"ltibia", "LeftLeg"},     {"lfoot", "LeftFoot"},        {"ltoes", "LeftToeBase"},
      {"rhipjoint", "RHipJoint"}, {"rfemur", "RightUpLeg"},    {"rtibia", "RightLeg"},
      {"rfoot", "RightFoot"},    {"rtoes", "RightToeBase"},    {"lowerback", "LowerBack"},
      {"upperback", "Spine"},    {"thorax", "Spine1"},         {"lowerneck", "Neck"},
      {"upperneck", "Neck1"},    {"head", "Head"},             {"lclavicle", "LeftShoulder"},
      {"lhumerus", "LeftArm"},   {"lradius", "LeftForeArm"},   {"lwrist", "LeftHand"},
      {"lhand", "LeftFingerBase"}, {"lfingers", "LeftHandFinger1"}, {"lthumb", "LThumb"},
      {"rclavicle", "RightShoulder"}, {"rhumerus", "RightArm"}, {"rradius", "RightForeArm"},
      {"rwrist", "RightHand"},   {"rhand", "RightFingerBase"}, {"rfingers", "RightHandFinger1"},
      {"rthumb", "RThumb"},
  };
  return m;
}

// cgspeed 3dsMax-friendly release (motions/cmu/131_*.bvh).
const Map& max_map() {
  static const Map m = {
      {"Hips", "Hips"},           {"LHipJoint", "LHipJoint"},   {"LeftHip", "LeftUpLeg"},
      {"LeftKnee", "LeftLeg"},    {"LeftAnkle", "LeftFoot"},    {"LeftToe", "LeftToeBase"},
      {"RHipJoint", "RHipJoint"}, {"RightHip", "RightUpLeg"},   {"RightKnee", "RightLeg"},
      {"RightAnkle", "RightFoot"}, {"RightToe", "RightToeBase"}, {"lowerback", "LowerBack"},
      {"Chest", "Spine"},         {"Chest2", "Spine1"},         {"lowerneck", "Neck"},
      {"Neck", "Neck1"},          {"Head", "Head"},             {"LeftCollar", "LeftShoulder"},
      {"LeftShoulder", "LeftArm"}, {"LeftElbow", "LeftForeArm"}, {"LeftWrist", "LeftHand"},
      {"lhand", "LeftFingerBase"}, {"LFingers", "LeftHandFinger1"}, {"LThumb", "LThumb"},
      {"RightCollar", "RightShoulder"}, {"RightShoulder", "RightArm"}, {"RightElbow", "RightForeArm"},
      {"RightWrist", "RightHand"}, {"rhand", "RightFingerBase"}, {"RFingers", "RightHandFinger1"},
      {"RThumb", "RThumb"},
  };
  return m;
}

// cgspeed Daz-friendly release: no toes, no hip joints of CMU's kind; the
// buttocks play LHipJoint's role and the index finger the finger bone.
const Map& daz_map() {
  static const Map m = {
      {"hip", "Hips"},          {"abdomen", "LowerBack"},   {"chest", "Spine1"},
      {"neck", "Neck"},         {"head", "Head"},           {"lCollar", "LeftShoulder"},
      {"lShldr", "LeftArm"},    {"lForeArm", "LeftForeArm"}, {"lHand", "LeftHand"},
      {"lThumb1", "LThumb"},    {"lIndex1", "LeftHandFinger1"}, {"rCollar", "RightShoulder"},
      {"rShldr", "RightArm"},   {"rForeArm", "RightForeArm"}, {"rHand", "RightHand"},
      {"rThumb1", "RThumb"},    {"rIndex1", "RightHandFinger1"}, {"lButtock", "LHipJoint"},
      {"lThigh", "LeftUpLeg"},  {"lShin", "LeftLeg"},       {"lFoot", "LeftFoot"},
      {"rButtock", "RHipJoint"}, {"rThigh", "RightUpLeg"},  {"rShin", "RightLeg"},
      {"rFoot", "RightFoot"},
  };
  return m;
}

bool has(std::span<const std::string> names, const char* n) {
  return std::find(names.begin(), names.end(), n) != names.end();
}

}  // namespace

const std::vector<std::string>& canonical_cmu_joints() {
  static const std::vector<std::string> names = {
      "Hips",          "LHipJoint",     "LeftUpLeg",       "LeftLeg",      "LeftFoot",
      "LeftToeBase",   "RHipJoint",     "RightUpLeg",      "RightLeg",     "RightFoot",
      "RightToeBase",  "LowerBack",     "Spine",           "Spine1",       "Neck",
      "Neck1",         "Head",          "LeftShoulder",    "LeftArm",      "LeftForeArm",
      "LeftHand",      "LeftFingerBase", "LeftHandFinger1", "LThumb",       "RightShoulder",
      "RightArm",      "RightForeArm",  "RightHand",       "RightFingerBase", "RightHandFinger1",
      "RThumb"};
  return names;
}

JointNaming detect_joint_naming(std::span<const std::string> names) {
  if (has(names, "lfemur") || has(names, "rfemur")) return JointNaming::Asf;
  if (has(names, "LeftHip") || has(names, "LeftCollar") || has(names, "Chest2")) return JointNaming::CmuMax;
  if (has(names, "hip") && (has(names, "lThigh") || has(names, "abdomen"))) return JointNaming::Daz;
  if (has(names, "Hips") && (has(names, "LeftUpLeg") || has(names, "LeftArm"))) return JointNaming::Canonical;
  return JointNaming::Unknown;
}

const char* to_string(JointNaming naming) {
  switch (naming) {
    case JointNaming::Canonical: return "canonical";
    case JointNaming::Asf: return "asf";
    case JointNaming::CmuMax: return "cmu-3dsmax";
    case JointNaming::Daz: return "daz";
    case JointNaming::Unknown: break;
  }
  return "unknown";
}

std::vector<std::string> canonical_joint_names(std::span<const std::string> names) {
  const JointNaming naming = detect_joint_naming(names);
  const Map* map = nullptr;
  switch (naming) {
    case JointNaming::Asf: map = &asf_map(); break;
    case JointNaming::CmuMax: map = &max_map(); break;
    case JointNaming::Daz: map = &daz_map(); break;
    default: break;
  }
  std::vector<std::string> out(names.begin(), names.end());
  for (auto& n : out) {
    if (map) {
      if (auto it = map->find(n); it != map->end()) n = it->second;
    } else if (n == "LeftHandIndex1" || n == "LFingers") {
      n = "LeftHandFinger1";
    } else if (n == "RightHandIndex1" || n == "RFingers") {
      n = "RightHandFinger1";
    }
  }
  return out;
}

}  // namespace omc
