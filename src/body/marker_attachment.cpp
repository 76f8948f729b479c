#include "openmocap/body/marker_attachment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "openmocap/core/error.hpp"

namespace omc {
namespace {

struct Hit {
  int triangle = -1;
  double t = 0;
  double u = 0, v = 0;  // barycentric of corners 1 and 2
  bool exit = false;    // the ray leaves the surface here (dir . outward normal > 0)
};

// Möller–Trumbore, no back-face culling, double precision.
bool intersect(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c, double& t,
               double& u, double& v) {
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return false;
  const double inv = 1.0 / det;
  const Vec3 s = o - a;
  // A small tolerance so that a ray through a shared edge or vertex (the
  // midline markers run exactly along x = 0) cannot slip between triangles.
  constexpr double eps = 1e-9;
  u = s.dot(p) * inv;
  if (u < -eps || u > 1.0 + eps) return false;
  const Vec3 q = s.cross(e1);
  v = d.dot(q) * inv;
  if (v < -eps || u + v > 1.0 + eps) return false;
  t = e2.dot(q) * inv;
  u = std::clamp(u, 0.0, 1.0);
  v = std::clamp(v, 0.0, 1.0 - u);
  return true;
}

enum class Pick { Outermost, Nearest };

// Largest gap (metres, scaled with the body) between consecutive hits that
// still counts as the same stretch of body along a ray.
constexpr double kMaxGap = 0.03;

// Every triangle. Nearest: the first hit with t in (t_min, t_max).
// Outermost: where the ray leaves the first stretch of body it crosses. The
// body may be a union of overlapping closed surfaces (the procedural body),
// so the hits sorted by t are walked with an inside-depth counter (the depth
// at the origin is #exits - #entries along the whole ray); the answer is the
// first hit after which the ray is outside (depth <= 0) and stays outside for
// more than `gap`: a medial knee ray stops at the inner skin of its own leg
// instead of crossing to the outer skin of the other leg, and a heel ray
// passes the end of the shank tube inside the foot.
std::optional<Hit> cast(const BodyInstance& body, const Vec3& o, const Vec3& d, Pick pick, double gap = kMaxGap,
                        double t_min = 0.0, double t_max = std::numeric_limits<double>::infinity()) {
  std::vector<Hit> hits;
  const auto& V = body.rest_vertices;
  for (int i = 0; i < body.triangle_count(); ++i) {
    const auto& tri = body.triangles[i];
    const Vec3 a = V[tri[0]].cast<double>(), b = V[tri[1]].cast<double>(), c = V[tri[2]].cast<double>();
    double t, u, v;
    if (!intersect(o, d, a, b, c, t, u, v)) continue;
    if (t <= t_min || t >= t_max) continue;
    hits.push_back(Hit{i, t, u, v, d.dot((b - a).cross(c - a)) > 0});
  }
  if (hits.empty()) return std::nullopt;
  std::sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) { return a.t < b.t; });
  if (pick == Pick::Nearest) return hits.front();
  int depth = 0;
  for (const Hit& h : hits) depth += h.exit ? 1 : -1;
  for (size_t k = 0; k < hits.size(); ++k) {
    depth += hits[k].exit ? -1 : 1;
    if (depth > 0 || !hits[k].exit) continue;
    if (k + 1 == hits.size() || hits[k + 1].t - hits[k].t > gap) return hits[k];
  }
  return hits.back();
}

SurfacePoint to_surface_point(const Hit& h, float normal_offset) {
  SurfacePoint p;
  p.triangle = h.triangle;
  const float u = static_cast<float>(h.u), v = static_cast<float>(h.v);
  p.barycentric = {1.f - u - v, u, v};
  p.normal_offset = normal_offset;
  return p;
}

// splitmix64: a small, portable, seedable generator (same numbers everywhere).
struct SplitMix {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  // Box–Muller pair.
  void normal2(double& a, double& b) {
    const double r = std::sqrt(-2.0 * std::log(uniform())), phi = 2.0 * M_PI * uniform();
    a = r * std::cos(phi);
    b = r * std::sin(phi);
  }
};

int joint_or_throw(const BodyInstance& body, const MarkerLayout& layout, const MarkerSpec& spec,
                   const std::string& joint) {
  auto j = body.skeleton.find(joint);
  if (!j)
    throw Error(fmt::format("marker layout '{}': marker '{}' names joint '{}', which the body lacks",
                            layout.name(), spec.name, joint));
  return *j;
}

}  // namespace

MarkerRay marker_ray(const BodyInstance& body, const MarkerLayout& layout, int marker) {
  const MarkerSpec& spec = layout.marker(marker);
  const MarkerLandmark& lm = spec.landmark;
  const int a = joint_or_throw(body, layout, spec, lm.at);
  Vec3 anchor = body.rest_joints[a];
  if (!lm.toward.empty()) {
    const int b = joint_or_throw(body, layout, spec, lm.toward);
    anchor += lm.t * (body.rest_joints[b] - body.rest_joints[a]);
  }
  const double scale = body.height() / 1.75;
  anchor += lm.shift * scale;
  MarkerRay ray;
  ray.origin = anchor;
  const double n = lm.dir.norm();
  if (!(n > 0))
    throw Error(fmt::format("marker layout '{}': marker '{}' has a zero direction", layout.name(), spec.name));
  ray.dir = lm.dir / n;
  return ray;
}

std::vector<AttachedMarker> attach_markers(const BodyInstance& body, const MarkerLayout& layout,
                                           const MarkerAttachmentOptions& options) {
  std::vector<AttachedMarker> out;
  out.reserve(layout.size());
  for (int i = 0; i < layout.size(); ++i) {
    const MarkerSpec& spec = layout.marker(i);
    const MarkerRay ray = marker_ray(body, layout, i);
    const double scale = body.height() / 1.75;
    auto hit = cast(body, ray.origin, ray.dir, Pick::Outermost, kMaxGap * scale);
    if (!hit)
      throw Error(fmt::format("marker layout '{}': the ray of marker '{}' (from {:.3f} {:.3f} {:.3f} along "
                              "{:.2f} {:.2f} {:.2f}) hits no skin",
                              layout.name(), spec.name, ray.origin.x(), ray.origin.y(), ray.origin.z(),
                              ray.dir.x(), ray.dir.y(), ray.dir.z()));
    SurfacePoint sp = to_surface_point(*hit, options.normal_offset);

    if (options.jitter_m > 0) {
      // Move along the surface: a Gaussian tangential step in the tangent
      // plane at the hit, then back onto the skin by a ray cast inwards along
      // the normal from a little outside (nearest hit = outer skin).
      SplitMix rng{options.seed * 0x100000001B3ull + static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull + 1};
      const Vec3 p = rest_point(body, SurfacePoint{sp.triangle, sp.barycentric, 0.f});
      const Vec3 n = rest_normal(body, sp);
      const Vec3 t1 = n.unitOrthogonal(), t2 = n.cross(t1);
      double g1, g2;
      rng.normal2(g1, g2);
      const Vec3 q = p + options.jitter_m * (g1 * t1 + g2 * t2);
      const double lift = 0.02 + 2.0 * options.jitter_m;
      if (auto h2 = cast(body, q + lift * n, -n, Pick::Nearest, 0.0, 0.0, 2.0 * lift))
        sp = to_surface_point(*h2, options.normal_offset);
    }

    AttachedMarker m;
    m.name = spec.name;
    m.point = sp;
    m.binding = bind_point(body, sp);
    m.dominant_joint = m.binding.joints[0];
    m.rest_position = rest_point(body, sp);
    out.push_back(std::move(m));
  }
  return out;
}

void skin_markers(const std::vector<AttachedMarker>& markers, const SkinWorkspace& ws, std::vector<Vec3>& out) {
  out.resize(markers.size());
  for (size_t i = 0; i < markers.size(); ++i) out[i] = skin_point(markers[i].binding, ws);
}

}  // namespace omc
