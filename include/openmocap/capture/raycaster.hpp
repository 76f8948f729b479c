#pragma once
// Ray casting against a deforming triangle mesh (the skinned body), behind
// one interface with two backends:
//  - Embree 3 (when built with it): the scene is DYNAMIC with LOW build
//    quality and the geometry REFIT, so update_vertices() refits the BVH
//    instead of rebuilding it (ARCHITECTURE.md, measured facts);
//  - BruteForce: the reference Möller–Trumbore test against every triangle
//    (the paper's formulation), vectorisable over triangles.
// Both count hits on either face of a triangle.
//
// Parts of the mesh that move rigidly (a skinned body's triangles whose
// corners all follow one joint with weight 1: 58% of the MakeHuman body) can
// be declared with set_rigid_parts(); Embree then moves each as one instance
// of a static BVH instead of refitting it every frame.
//
// One Raycaster per thread: it holds the mesh of that thread's current
// frame. Queries are const and may run concurrently on one raycaster once
// set_mesh/update_vertices returned; those two must not overlap queries.
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/core/types.hpp"

namespace omc {

enum class RaycasterKind { Embree, BruteForce };
const char* to_string(RaycasterKind kind);
/// "embree" or "bruteforce" (also "brute-force", "mt"); throws omc::Error.
RaycasterKind parse_raycaster_kind(const std::string& name);
/// True when this build has the Embree backend.
bool embree_available();

struct RayHit {
  float t = std::numeric_limits<float>::infinity();  ///< distance along the unit direction
  int triangle = -1;                                   ///< -1: no hit
  bool hit() const { return triangle >= 0; }
};

class Raycaster {
 public:
  virtual ~Raycaster() = default;
  virtual RaycasterKind kind() const = 0;

  /// Sets the mesh (first call builds the acceleration structure). The
  /// triangle list and vertex count are then fixed; vertices are copied.
  virtual void set_mesh(const Vec3f* vertices, int n_vertices, const std::array<int, 3>* triangles,
                        int n_triangles) = 0;
  /// New positions for the same n_vertices vertices (Embree: refit).
  virtual void update_vertices(const Vec3f* vertices) = 0;

  /// Optional hint, given before set_mesh: triangle_part[t] >= 0 names a
  /// part whose triangles all move by one affine map from set_mesh's
  /// vertices in every update_vertices (e.g. every corner skinned to the
  /// same joint with weight 1; see BodyInstance::triangle_rigid_joint); -1:
  /// the triangle deforms. Results are the same with or without it (up to
  /// float round-off); only the speed changes. Embree moves each large part
  /// as one instance instead of refitting it, the map fitted to four of its
  /// vertices; update_vertices throws omc::Error when a fifth vertex is off
  /// that map (a part that is not rigid). The brute force ignores the hint.
  /// An empty vector clears it; set_mesh throws when the size is not its
  /// triangle count.
  virtual void set_rigid_parts(std::vector<int> triangle_part) { (void)triangle_part; }

  /// True when a triangle is hit at a distance t from `from` with
  /// 0 <= t < |to - from| - epsilon (the paper's eq. 4 with a margin, so a
  /// marker is not hidden by the skin it sits on). False when
  /// |to - from| <= epsilon.
  virtual bool occluded(const Vec3f& from, const Vec3f& to, float epsilon) const = 0;
  /// Nearest hit with 0 <= t <= tmax along the unit direction `dir`.
  virtual RayHit nearest_hit(const Vec3f& origin, const Vec3f& dir, float tmax) const = 0;

  int vertex_count() const { return n_vertices_; }
  int triangle_count() const { return n_triangles_; }
  /// The vertices that update_vertices reads, ascending; empty: all of
  /// them. Set by set_mesh. A caller may compute only these each frame
  /// (skin only them) and leave the others stale: Embree with rigid parts
  /// reads the deforming triangles' corners and four or five vertices per
  /// part, not the parts' insides.
  const std::vector<int>& vertices_read() const { return vertices_read_; }

 protected:
  int n_vertices_ = 0;
  int n_triangles_ = 0;
  std::vector<int> vertices_read_;
};

/// Throws omc::Error for Embree in a build without it.
std::unique_ptr<Raycaster> make_raycaster(RaycasterKind kind);

/// Shortest distance between the segment [from, to] and any edge of the
/// triangles (brute force, double precision), for classifying rays on which
/// backends may legitimately disagree (a ray through a shared edge or vertex).
double segment_to_nearest_edge(const Vec3f& from, const Vec3f& to, const Vec3f* vertices,
                               const std::array<int, 3>* triangles, int n_triangles);

}  // namespace omc
