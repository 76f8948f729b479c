#pragma once
// What the rotation net reads per token. With SolverConfig::rotation_relative
// off, a marker token reads its aligned position and a joint token its aligned
// joint position (3 numbers each). On, each token also reads the vectors that
// determine a segment's orientation, so that attention need not learn to
// subtract positions:
//   marker k: [m_k, m_k - p_anchor(k)]                       (6)
//   joint j:  [p_j, p_j - p_parent(j), p_c - p_j for its first C children]
//             (6 + 3 C, C = the most children of any joint; missing children
//             and the root's parent give zeros)
//   with SolverConfig::rotation_joint_markers, joint j also reads
//             [m_k - p_j for the markers k anchored on j]
//             (3 S more, S = the most markers anchored on one joint; in
//             marker order, missing ones give zeros)
// The libtorch twin is train::rotation_input (src/train/nets.cpp); a test
// checks that they agree.
#include <vector>

#include "openmocap/solver/model_config.hpp"

namespace omc {

struct RotationFeatureLayout {
  bool relative = false;
  int marker_dim = 3;  ///< numbers per marker token input
  int joint_dim = 3;   ///< numbers per joint token input
  int max_children = 0;
  /// J: the parent of each joint, the joint itself for the root (so that its
  /// parent vector is zero).
  std::vector<int> parent;
  /// J x max_children, row-major: child indices, padded with the joint itself.
  std::vector<int> children;
  /// K: each marker's anchor joint (SolverConfig::marker_anchors).
  std::vector<int> anchor;
  int max_joint_markers = 0;  ///< S; 0 without rotation_joint_markers
  /// J x max_joint_markers, row-major: the markers anchored on each joint in
  /// marker order, padded with -1.
  std::vector<int> joint_markers;
};

/// The feature layout of `config` (validated).
RotationFeatureLayout rotation_feature_layout(const SolverConfig& config);

/// One frame: markers [K*3] and joints [J*3] (aligned frame) into
/// marker_features [K*marker_dim] and joint_features [J*joint_dim].
void rotation_features(const RotationFeatureLayout& layout, const float* markers, const float* joints,
                       float* marker_features, float* joint_features);

}  // namespace omc
