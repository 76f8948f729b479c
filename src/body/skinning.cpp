#include "openmocap/body/skinning.hpp"

#include <algorithm>
#include <array>
#include <cstdint>

#include "openmocap/core/error.hpp"

namespace omc {

void compute_skinning_matrices(const BodyInstance& body, const Pose& pose, SkinWorkspace& ws) {
  const int nj = body.joint_count();
  if (static_cast<int>(pose.positions.size()) != nj || static_cast<int>(pose.rotations.size()) != nj)
    throw Error("skin: the pose has " + std::to_string(pose.positions.size()) + " joints, the body " +
                std::to_string(nj));
  ws.joint_matrices.resize(nj);
  for (int j = 0; j < nj; ++j) {
    const Mat3 R = pose.rotations[j].toRotationMatrix();
    const Vec3 t = pose.positions[j] - R * body.rest_joints[j];
    ws.joint_matrices[j].leftCols<3>() = R.cast<float>();
    ws.joint_matrices[j].col(3) = t.cast<float>();
  }
}

namespace {

/// The arrays one skinning loop reads, taken out of their vectors once (so
/// that the loop need not reload them after every store).
struct SkinArrays {
  const Mat34f* M;
  const std::array<std::uint16_t, SkinWeights::kMaxInfluences>* J;
  const std::array<float, SkinWeights::kMaxInfluences>* W;
  const Vec3f* P;
  const Vec3f* N;
  SkinArrays(const BodyInstance& body, const SkinWorkspace& ws)
      : M(ws.joint_matrices.data()), J(body.weights.joints.data()), W(body.weights.weights.data()),
        P(body.rest_vertices.data()), N(body.rest_normals.data()) {}
};

/// Skins vertex i into out[i] (and normals[i] when kNormals). All
/// four slots, unused ones with weight 0 on joint 0: no branch to
/// mispredict, and w * M adds exactly 0 (the profile's hot loop; RESULTS,
/// "Capture speed"); one influence (62% of the MakeHuman vertices) is a
/// rigid transform.
template <bool kNormals>
inline void skin_vertex(const SkinArrays& a, int i, Vec3f* out, Vec3f* normals) {
  static_assert(SkinWeights::kMaxInfluences == 4);
  const auto& j = a.J[i];
  const auto& w = a.W[i];
  if (w[1] == 0.f) {
    const Mat34f& A = a.M[j[0]];
    out[i] = A.leftCols<3>() * a.P[i] + A.col(3);
    if constexpr (kNormals) normals[i] = (A.leftCols<3>() * a.N[i]).normalized();
    return;
  }
  const Mat34f A = w[0] * a.M[j[0]] + w[1] * a.M[j[1]] + w[2] * a.M[j[2]] + w[3] * a.M[j[3]];
  out[i] = A.leftCols<3>() * a.P[i] + A.col(3);
  if constexpr (kNormals) normals[i] = (A.leftCols<3>() * a.N[i]).normalized();
}

}  // namespace

void skin_vertices(const BodyInstance& body, SkinWorkspace& ws, bool with_normals) {
  const int nv = body.vertex_count();
  ws.vertices.resize(nv);
  if (with_normals) ws.normals.resize(nv);
  const SkinArrays a(body, ws);
  Vec3f* out = ws.vertices.data();
  if (with_normals)
    for (int i = 0; i < nv; ++i) skin_vertex<true>(a, i, out, ws.normals.data());
  else
    for (int i = 0; i < nv; ++i) skin_vertex<false>(a, i, out, nullptr);
}

void skin_vertex_subset(const BodyInstance& body, SkinWorkspace& ws, const std::vector<int>& only) {
  if (ws.vertices.size() != size_t(body.vertex_count()))
    throw Error("skinning: " + std::to_string(ws.vertices.size()) + " vertices in the workspace, the body has " +
                std::to_string(body.vertex_count()) + " (skin every vertex once first)");
  const SkinArrays a(body, ws);
  Vec3f* out = ws.vertices.data();
  for (int i : only) skin_vertex<false>(a, i, out, nullptr);
}

void skin(const BodyInstance& body, const Pose& pose, SkinWorkspace& ws, bool with_normals) {
  compute_skinning_matrices(body, pose, ws);
  skin_vertices(body, ws, with_normals);
}

static const std::array<int, 3>& checked_triangle(const BodyInstance& body, const SurfacePoint& p) {
  if (p.triangle < 0 || p.triangle >= body.triangle_count())
    throw Error("surface point: triangle " + std::to_string(p.triangle) + " out of range (" +
                std::to_string(body.triangle_count()) + " triangles)");
  return body.triangles[p.triangle];
}

Vec3 rest_normal(const BodyInstance& body, const SurfacePoint& p) {
  const auto& t = checked_triangle(body, p);
  Vec3f n = Vec3f::Zero();
  for (int c = 0; c < 3; ++c) n += p.barycentric[c] * body.rest_normals[t[c]];
  if (n.norm() < 1e-6f) {
    const auto& v = body.rest_vertices;
    n = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
  }
  return n.normalized().cast<double>();
}

Vec3 rest_point(const BodyInstance& body, const SurfacePoint& p) {
  const auto& t = checked_triangle(body, p);
  Vec3 x = Vec3::Zero();
  for (int c = 0; c < 3; ++c) x += double(p.barycentric[c]) * body.rest_vertices[t[c]].cast<double>();
  return x + double(p.normal_offset) * rest_normal(body, p);
}

PointBinding bind_point(const BodyInstance& body, const SurfacePoint& p) {
  const auto& t = checked_triangle(body, p);
  PointBinding b;
  b.rest = rest_point(body, p).cast<float>();
  std::array<std::pair<float, int>, 3 * SkinWeights::kMaxInfluences> all{};
  int n = 0;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      float w = p.barycentric[c] * body.weights.weights[t[c]][k];
      if (w <= 0) continue;
      int j = body.weights.joints[t[c]][k];
      int m = 0;
      while (m < n && all[m].second != j) ++m;
      if (m == n) all[n++] = {0.f, j};
      all[m].first += w;
    }
  std::sort(all.begin(), all.begin() + n, [](auto& a, auto& c) { return a.first > c.first; });
  n = std::min(n, PointBinding::kMaxInfluences);
  float sum = 0;
  for (int k = 0; k < n; ++k) sum += all[k].first;
  if (n == 0 || sum <= 0) {  // barycentric outside the triangle: fall back to the dominant joint
    b.count = 1;
    b.joints[0] = static_cast<std::uint16_t>(body.triangle_dominant_joint[p.triangle]);
    b.weights[0] = 1;
    return b;
  }
  for (int k = 0; k < n; ++k) {
    b.joints[k] = static_cast<std::uint16_t>(all[k].second);
    b.weights[k] = all[k].first / sum;
  }
  b.count = n;
  return b;
}

Vec3 skin_point(const PointBinding& b, const SkinWorkspace& ws) {
  Mat34f A = Mat34f::Zero();
  for (int k = 0; k < b.count; ++k) A += b.weights[k] * ws.joint_matrices[b.joints[k]];
  return (A.leftCols<3>() * b.rest + A.col(3)).cast<double>();
}

Vec3 skin_point(const BodyInstance& body, const SurfacePoint& p, const SkinWorkspace& ws) {
  return skin_point(bind_point(body, p), ws);
}

}  // namespace omc
