#include "openmocap/solver/rotation_features.hpp"

#include <algorithm>
#include <cstddef>

namespace omc {

RotationFeatureLayout rotation_feature_layout(const SolverConfig& c) {
  c.validate();
  RotationFeatureLayout l;
  l.relative = c.rotation_relative;
  if (!l.relative) return l;
  const int J = c.num_joints();
  std::vector<std::vector<int>> kids(static_cast<size_t>(J));
  l.parent.resize(static_cast<size_t>(J));
  for (int j = 0; j < J; ++j) {
    l.parent[j] = c.parents[j] < 0 ? j : c.parents[j];
    if (c.parents[j] >= 0) kids[c.parents[j]].push_back(j);
  }
  for (const auto& k : kids) l.max_children = std::max(l.max_children, static_cast<int>(k.size()));
  l.children.assign(static_cast<size_t>(J) * l.max_children, 0);
  for (int j = 0; j < J; ++j)
    for (int i = 0; i < l.max_children; ++i)
      l.children[static_cast<size_t>(j) * l.max_children + i] = i < static_cast<int>(kids[j].size()) ? kids[j][i] : j;
  l.anchor = c.marker_anchors;
  if (c.rotation_joint_markers) {
    std::vector<std::vector<int>> on(static_cast<size_t>(J));
    for (int k = 0; k < static_cast<int>(l.anchor.size()); ++k) on[l.anchor[k]].push_back(k);
    for (const auto& v : on) l.max_joint_markers = std::max(l.max_joint_markers, static_cast<int>(v.size()));
    l.joint_markers.assign(static_cast<size_t>(J) * l.max_joint_markers, -1);
    for (int j = 0; j < J; ++j)
      std::copy(on[j].begin(), on[j].end(), l.joint_markers.begin() + static_cast<std::ptrdiff_t>(j) * l.max_joint_markers);
  }
  l.marker_dim = 6;
  l.joint_dim = 6 + 3 * l.max_children + 3 * l.max_joint_markers;
  return l;
}

void rotation_features(const RotationFeatureLayout& l, const float* m, const float* p, float* mf, float* jf) {
  const int K = static_cast<int>(l.anchor.size()), J = static_cast<int>(l.parent.size());
  auto put_diff = [](float* out, const float* a, const float* b) {
    for (int i = 0; i < 3; ++i) out[i] = a[i] - b[i];
  };
  for (int k = 0; k < K; ++k) {
    float* o = mf + k * l.marker_dim;
    std::copy(m + 3 * k, m + 3 * k + 3, o);
    put_diff(o + 3, m + 3 * k, p + 3 * l.anchor[k]);
  }
  for (int j = 0; j < J; ++j) {
    float* o = jf + j * l.joint_dim;
    std::copy(p + 3 * j, p + 3 * j + 3, o);
    put_diff(o + 3, p + 3 * j, p + 3 * l.parent[j]);
    for (int i = 0; i < l.max_children; ++i)
      put_diff(o + 6 + 3 * i, p + 3 * l.children[static_cast<size_t>(j) * l.max_children + i], p + 3 * j);
    float* om = o + 6 + 3 * l.max_children;
    for (int s = 0; s < l.max_joint_markers; ++s) {
      const int k = l.joint_markers[static_cast<size_t>(j) * l.max_joint_markers + s];
      if (k < 0)
        std::fill(om + 3 * s, om + 3 * s + 3, 0.0f);
      else
        put_diff(om + 3 * s, m + 3 * k, p + 3 * j);
    }
  }
}

}  // namespace omc
