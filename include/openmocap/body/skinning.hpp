#pragma once
// Linear blend skinning of a BodyInstance for a pose of its skeleton, and of
// surface points (marker attachments). Rest rotations are identity, so the
// skinning matrix of joint j is x -> R_j (x - rest_j) + p_j with (R_j, p_j)
// the world rotation and position of the FK Pose. Per frame: one matrix per
// joint, then a tight float loop over vertices; nothing is allocated once the
// workspace has its size.
#include <array>
#include <vector>

#include "openmocap/body/body.hpp"
#include "openmocap/skeleton/kinematics.hpp"

namespace omc {

using Mat34f = Eigen::Matrix<float, 3, 4>;

/// Per-thread skinning state, reused between frames.
struct SkinWorkspace {
  std::vector<Mat34f> joint_matrices;  ///< world-from-rest per joint
  std::vector<Vec3f> vertices;         ///< skinned positions
  std::vector<Vec3f> normals;          ///< skinned normals (when asked)
};

/// A point on the body surface: a triangle, barycentric weights of its three
/// corners (sum 1) and an offset along the interpolated rest normal (metres,
/// positive = outside, e.g. marker radius + skin gap).
struct SurfacePoint {
  int triangle = 0;
  std::array<float, 3> barycentric{1.f / 3, 1.f / 3, 1.f / 3};
  float normal_offset = 0.f;
};

/// A surface point bound to the skeleton: its rest position and the blended
/// weights of the triangle's corners (up to 8 influences, renormalised).
struct PointBinding {
  static constexpr int kMaxInfluences = 8;
  Vec3f rest{0, 0, 0};
  std::array<std::uint16_t, kMaxInfluences> joints{};
  std::array<float, kMaxInfluences> weights{};
  int count = 0;
};

/// Fills ws.joint_matrices from the pose (pose of body.skeleton).
void compute_skinning_matrices(const BodyInstance& body, const Pose& pose, SkinWorkspace& ws);
/// Skins all vertices (and normals when `with_normals`) into ws.
void skin(const BodyInstance& body, const Pose& pose, SkinWorkspace& ws, bool with_normals = false);
/// Skins vertices with ws.joint_matrices already computed.
void skin_vertices(const BodyInstance& body, SkinWorkspace& ws, bool with_normals = false);
/// Skins only the vertices `only` (indices; the others keep their values:
/// ws.vertices must already hold the body's vertex count), no normals. For a
/// caller that needs only some vertices, e.g. Raycaster::vertices_read.
void skin_vertex_subset(const BodyInstance& body, SkinWorkspace& ws, const std::vector<int>& only);

/// Rest position of a surface point (throws omc::Error for a bad triangle).
Vec3 rest_point(const BodyInstance& body, const SurfacePoint& point);
/// Interpolated unit rest normal at a surface point.
Vec3 rest_normal(const BodyInstance& body, const SurfacePoint& point);
PointBinding bind_point(const BodyInstance& body, const SurfacePoint& point);
/// World position of a bound point (ws.joint_matrices must be computed).
Vec3 skin_point(const PointBinding& binding, const SkinWorkspace& ws);
/// Convenience: bind + skin (ws.joint_matrices must be computed).
Vec3 skin_point(const BodyInstance& body, const SurfacePoint& point, const SkinWorkspace& ws);

}  // namespace omc
