#include "openmocap/solver/random_weights.hpp"

#include "openmocap/solver/rotation_features.hpp"

#include <random>
#include <string>
#include <vector>

namespace omc {

NpzArchive random_solver_weights(const SolverConfig& c, unsigned seed, float stddev) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0, stddev);
  NpzArchive w;
  auto add = [&](const std::string& name, std::vector<std::size_t> shape) {
    std::size_t size = 1;
    for (auto s : shape) size *= s;
    std::vector<float> v(size);
    for (auto& x : v) x = n(rng);
    w[name] = NpyArray::from_floats(shape, v.data());
  };
  const std::size_t W = c.width, K = c.num_markers(), J = c.num_joints(), H = c.mlp_ratio * c.width;
  auto linear = [&](const std::string& p, std::size_t in, std::size_t out) {
    add(p + ".weight", {out, in});
    add(p + ".bias", {out});
  };
  auto norm = [&](const std::string& p) {
    add(p + ".weight", {W});
    add(p + ".bias", {W});
  };
  auto blocks = [&](const std::string& p, int depth) {
    for (int i = 0; i < depth; ++i) {
      const auto b = p + ".blocks." + std::to_string(i);
      norm(b + ".norm1");
      linear(b + ".qkv", W, 3 * W);
      linear(b + ".proj", W, W);
      norm(b + ".norm2");
      linear(b + ".fc1", W, H);
      linear(b + ".fc2", H, W);
    }
    norm(p + ".norm");
  };
  linear("position.embed_in", 3, W);
  linear("position.embed_out", W, W);
  add("position.marker_id", {K, W});
  add("position.occluded_token", {W});
  add("position.joint_query", {J, W});
  blocks("position", c.depth);
  linear("position.marker_head", W, 3);
  linear("position.joint_head", W, 3);
  const RotationFeatureLayout features = rotation_feature_layout(c);
  linear("rotation.marker_embed_in", features.marker_dim, W);
  linear("rotation.marker_embed_out", W, W);
  add("rotation.marker_id", {K, W});
  if (c.use_joint_tokens) {
    linear("rotation.joint_embed_in", features.joint_dim, W);
    linear("rotation.joint_embed_out", W, W);
  }
  add("rotation.joint_query", {J, W});
  blocks("rotation", c.rot_depth);
  linear("rotation.head", W, 6);
  return w;
}

}  // namespace omc
