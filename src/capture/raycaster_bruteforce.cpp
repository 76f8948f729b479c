// Reference ray caster: the Möller–Trumbore test (Möller and Trumbore 1997,
// the paper's eqs. 1-4) against every triangle of the mesh. The triangles
// are kept as structure-of-arrays (first corner and two edges), refreshed by
// update_vertices, so the loop over triangles vectorises; occlusion queries
// stop at the first block of 64 triangles that holds a hit.
#include <algorithm>
#include <cmath>
#include <vector>

#include "openmocap/capture/raycaster.hpp"
#include "raycaster_detail.hpp"
#include "openmocap/core/error.hpp"

namespace omc {
namespace {

class BruteForceRaycaster final : public Raycaster {
 public:
  RaycasterKind kind() const override { return RaycasterKind::BruteForce; }

  void set_mesh(const Vec3f* vertices, int n_vertices, const std::array<int, 3>* triangles,
                int n_triangles) override {
    detail::validate_mesh(n_vertices, triangles, n_triangles);
    n_vertices_ = n_vertices;
    n_triangles_ = n_triangles;
    tris_.assign(triangles, triangles + n_triangles);
    for (auto* a : {&v0x_, &v0y_, &v0z_, &e1x_, &e1y_, &e1z_, &e2x_, &e2y_, &e2z_}) a->assign(n_triangles, 0.f);
    update_vertices(vertices);
  }

  void update_vertices(const Vec3f* v) override {
    const int n = n_triangles_;
    for (int i = 0; i < n; ++i) {
      const Vec3f& a = v[tris_[i][0]];
      const Vec3f& b = v[tris_[i][1]];
      const Vec3f& c = v[tris_[i][2]];
      v0x_[i] = a.x(), v0y_[i] = a.y(), v0z_[i] = a.z();
      e1x_[i] = b.x() - a.x(), e1y_[i] = b.y() - a.y(), e1z_[i] = b.z() - a.z();
      e2x_[i] = c.x() - a.x(), e2y_[i] = c.y() - a.y(), e2z_[i] = c.z() - a.z();
    }
  }

  bool occluded(const Vec3f& from, const Vec3f& to, float epsilon) const override {
    const Vec3f d = to - from;
    const float dist = d.norm();
    const float tmax = dist - epsilon;
    if (!(tmax > 0.f)) return false;
    const Vec3f dir = d / dist;
    constexpr int kBlock = 64;
    for (int base = 0; base < n_triangles_; base += kBlock) {
      const int end = std::min(base + kBlock, n_triangles_);
      if (any_hit(from, dir, tmax, base, end)) return true;
    }
    return false;
  }

  RayHit nearest_hit(const Vec3f& o, const Vec3f& dir, float tmax) const override {
    RayHit best;
    for (int i = 0; i < n_triangles_; ++i) {
      float t;
      if (hit(o, dir, i, t) && t >= 0.f && t <= tmax && t < best.t) best.t = t, best.triangle = i;
    }
    return best;
  }

 private:
  // One Möller–Trumbore test; both faces; returns the distance in t.
  bool hit(const Vec3f& o, const Vec3f& d, int i, float& t) const {
    const float px = d.y() * e2z_[i] - d.z() * e2y_[i];
    const float py = d.z() * e2x_[i] - d.x() * e2z_[i];
    const float pz = d.x() * e2y_[i] - d.y() * e2x_[i];
    const float det = e1x_[i] * px + e1y_[i] * py + e1z_[i] * pz;
    if (std::abs(det) < kDetEpsilon) return false;
    const float inv = 1.f / det;
    const float sx = o.x() - v0x_[i], sy = o.y() - v0y_[i], sz = o.z() - v0z_[i];
    const float u = (sx * px + sy * py + sz * pz) * inv;
    const float qx = sy * e1z_[i] - sz * e1y_[i];
    const float qy = sz * e1x_[i] - sx * e1z_[i];
    const float qz = sx * e1y_[i] - sy * e1x_[i];
    const float v = (d.x() * qx + d.y() * qy + d.z() * qz) * inv;
    t = (e2x_[i] * qx + e2y_[i] * qy + e2z_[i] * qz) * inv;
    return u >= 0.f && v >= 0.f && u + v <= 1.f;
  }

  // The same test, branch-free over [begin, end) so that it vectorises.
  bool any_hit(const Vec3f& o, const Vec3f& d, float tmax, int begin, int end) const {
    const float dx = d.x(), dy = d.y(), dz = d.z(), ox = o.x(), oy = o.y(), oz = o.z();
    const float* __restrict v0x = v0x_.data();
    const float* __restrict v0y = v0y_.data();
    const float* __restrict v0z = v0z_.data();
    const float* __restrict e1x = e1x_.data();
    const float* __restrict e1y = e1y_.data();
    const float* __restrict e1z = e1z_.data();
    const float* __restrict e2x = e2x_.data();
    const float* __restrict e2y = e2y_.data();
    const float* __restrict e2z = e2z_.data();
    int any = 0;
    for (int i = begin; i < end; ++i) {
      const float px = dy * e2z[i] - dz * e2y[i];
      const float py = dz * e2x[i] - dx * e2z[i];
      const float pz = dx * e2y[i] - dy * e2x[i];
      const float det = e1x[i] * px + e1y[i] * py + e1z[i] * pz;
      const float inv = 1.f / det;
      const float sx = ox - v0x[i], sy = oy - v0y[i], sz = oz - v0z[i];
      const float u = (sx * px + sy * py + sz * pz) * inv;
      const float qx = sy * e1z[i] - sz * e1y[i];
      const float qy = sz * e1x[i] - sx * e1z[i];
      const float qz = sx * e1y[i] - sy * e1x[i];
      const float v = (dx * qx + dy * qy + dz * qz) * inv;
      const float t = (e2x[i] * qx + e2y[i] * qy + e2z[i] * qz) * inv;
      any |= int(std::abs(det) >= kDetEpsilon) & int(u >= 0.f) & int(v >= 0.f) & int(u + v <= 1.f) &
             int(t >= 0.f) & int(t < tmax);
    }
    return any != 0;
  }

  // |det| = |e1 . (d x e2)| = twice the triangle's area projected across the
  // unit ray direction; below this (m^2) the ray is parallel to the triangle.
  static constexpr float kDetEpsilon = 1e-12f;

  std::vector<std::array<int, 3>> tris_;
  std::vector<float> v0x_, v0y_, v0z_, e1x_, e1y_, e1z_, e2x_, e2y_, e2z_;
};

}  // namespace

namespace detail {
std::unique_ptr<Raycaster> make_bruteforce_raycaster() { return std::make_unique<BruteForceRaycaster>(); }
}  // namespace detail

}  // namespace omc
