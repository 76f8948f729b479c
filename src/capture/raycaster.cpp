#include "openmocap/capture/raycaster.hpp"
#include "raycaster_detail.hpp"

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc {

namespace detail {
void validate_mesh(int n_vertices, const std::array<int, 3>* triangles, int n_triangles) {
  if (n_vertices < 0 || n_triangles < 0) throw Error("ray caster: negative mesh size");
  for (int i = 0; i < n_triangles; ++i)
    for (int c = 0; c < 3; ++c)
      if (triangles[i][c] < 0 || triangles[i][c] >= n_vertices)
        throw Error("ray caster: triangle " + std::to_string(i) + " has vertex " +
                    std::to_string(triangles[i][c]) + " out of range");
}
}  // namespace detail

const char* to_string(RaycasterKind kind) {
  switch (kind) {
    case RaycasterKind::Embree: return "embree";
    case RaycasterKind::BruteForce: return "bruteforce";
  }
  return "?";
}

RaycasterKind parse_raycaster_kind(const std::string& name) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "embree") return RaycasterKind::Embree;
  if (n == "bruteforce" || n == "brute-force" || n == "brute_force" || n == "mt" || n == "moller-trumbore")
    return RaycasterKind::BruteForce;
  throw Error("unknown ray caster '" + name + "' (embree, bruteforce)");
}

bool embree_available() {
#ifdef OPENMOCAP_HAVE_EMBREE
  return true;
#else
  return false;
#endif
}

std::unique_ptr<Raycaster> make_raycaster(RaycasterKind kind) {
  if (kind == RaycasterKind::BruteForce) return detail::make_bruteforce_raycaster();
  auto r = detail::make_embree_raycaster();
  if (!r) throw Error("this build has no Embree: use the bruteforce ray caster");
  return r;
}

namespace {
/// Closest distance between segments [p0, p1] and [q0, q1] (Ericson, RTCD 5.1.9).
double segment_segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  const double tiny = 1e-30;
  if (a <= tiny && e <= tiny) return r.norm();
  if (a <= tiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= tiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > tiny ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}
}  // namespace

double segment_to_nearest_edge(const Vec3f& from, const Vec3f& to, const Vec3f* vertices,
                               const std::array<int, 3>* triangles, int n_triangles) {
  const Vec3 p0 = from.cast<double>(), p1 = to.cast<double>();
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n_triangles; ++i)
    for (int e = 0; e < 3; ++e) {
      const int a = triangles[i][e], b = triangles[i][(e + 1) % 3];
      best = std::min(best, segment_segment_distance(p0, p1, vertices[a].cast<double>(), vertices[b].cast<double>()));
    }
  return best;
}

}  // namespace omc
