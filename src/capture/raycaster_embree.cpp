// Embree 3 ray caster. The body deforms every frame, so the BVH is refitted,
// not rebuilt: the scene is RTC_SCENE_FLAG_DYNAMIC with
// RTC_BUILD_QUALITY_LOW and the triangle geometry RTC_BUILD_QUALITY_REFIT —
// the only combination that refits in Embree 3.13 (every other one rebuilds,
// 20-40x slower; ARCHITECTURE.md, measured facts). Per frame:
// rtcUpdateGeometryBuffer + rtcCommitGeometry + rtcCommitScene, the commit
// serial in the calling thread (callers parallelise over frames). Occlusion
// uses rtcOccluded1 with tfar = distance - epsilon.
//
// Declared rigid parts (Raycaster::set_rigid_parts) of at least
// kMinInstancedTriangles triangles become instances of static BVHs, placed
// each frame by the affine map fitted to four of their vertices; only the
// other triangles are refitted (docs/RESULTS.md, "Capture speed").
//
// Most body meshes are triangulated quads, so consecutive triangles that share
// an edge are handed to Embree as one quad whose split is exactly those two
// triangles (Embree splits quad v0..v3 into v0,v1,v3 and v2,v3,v1): the same
// surface, half the primitives, and a refit about twice as cheap
// (docs/RESULTS.md, "Capture speed").
#include <memory>
#include <vector>

#include "openmocap/capture/raycaster.hpp"
#include "raycaster_detail.hpp"

#ifdef OPENMOCAP_HAVE_EMBREE
#include <embree3/rtcore.h>

#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <string>

#include "openmocap/core/error.hpp"

namespace omc {
namespace {

/// One Embree quad: four vertex indices and the triangles it stands for
/// (second = -1 for a lone triangle, stored as v0,v1,v2,v2).
struct QuadPrimitive {
  std::array<unsigned, 4> v{};
  int first = 0;
  int second = -1;
};

/// Pairs triangle i with i+1 when i+1 holds i's edge (x,y) as (y,x): then
/// the quad (y', z', w', x') with the shared edge as Embree's diagonal
/// reproduces both triangles with their winding.
std::vector<QuadPrimitive> pair_triangles(const std::array<int, 3>* t, int n) {
  std::vector<QuadPrimitive> quads;
  quads.reserve(size_t(n));
  auto u = [](int x) { return static_cast<unsigned>(x); };
  for (int i = 0; i < n; ++i) {
    QuadPrimitive q;
    q.first = i;
    q.v = {u(t[i][0]), u(t[i][1]), u(t[i][2]), u(t[i][2])};
    if (i + 1 < n) {
      // Find an edge a->b of triangle i (c the third corner) that triangle
      // i+1 has as b->a (d its third corner): triangles (a,b,c) and (b,a,d).
      for (int e = 0; e < 3 && q.second < 0; ++e) {
        const int a = t[i][e], b = t[i][(e + 1) % 3], c = t[i][(e + 2) % 3];
        for (int f = 0; f < 3; ++f) {
          if (t[i + 1][f] != b || t[i + 1][(f + 1) % 3] != a) continue;
          const int d = t[i + 1][(f + 2) % 3];
          if (d == c) break;  // the same triangle flipped: not a quad
          // Quad (c, a, d, b): Embree's halves are (c,a,b) = triangle i and
          // (d,b,a) = triangle i+1, both with their own winding.
          q.v = {u(c), u(a), u(d), u(b)};
          q.second = i + 1;
          break;
        }
      }
    }
    if (q.second >= 0) ++i;
    quads.push_back(q);
  }
  return quads;
}

const char* embree_error_name(RTCError e) {
  switch (e) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "?";
}

/// One Embree device for the process, shared by every raycaster (a device
/// owns thread pools and caches; scenes are per raycaster).
std::shared_ptr<RTCDeviceTy> shared_device() {
  static std::mutex mutex;
  static std::weak_ptr<RTCDeviceTy> weak;
  std::lock_guard lock(mutex);
  if (auto d = weak.lock()) return d;
  // OPENMOCAP_EMBREE_CONFIG: an Embree device configuration string (e.g.
  // "threads=1"), for tuning; default: Embree's defaults.
  const char* config = std::getenv("OPENMOCAP_EMBREE_CONFIG");
  RTCDevice dev = rtcNewDevice(config && *config ? config : nullptr);
  if (!dev) throw Error(std::string("Embree: rtcNewDevice failed: ") + embree_error_name(rtcGetDeviceError(nullptr)));
  std::shared_ptr<RTCDeviceTy> d(dev, [](RTCDevice x) { rtcReleaseDevice(x); });
  weak = d;
  return d;
}

/// Quads of the triangles `subset` (indices into t), with Quad::first/second
/// naming the original triangles.
std::vector<QuadPrimitive> pair_subset(const std::array<int, 3>* t, const std::vector<int>& subset) {
  std::vector<std::array<int, 3>> tris(subset.size());
  for (size_t i = 0; i < subset.size(); ++i) tris[i] = t[subset[i]];
  std::vector<QuadPrimitive> quads = pair_triangles(tris.data(), static_cast<int>(tris.size()));
  for (QuadPrimitive& q : quads) {
    q.first = subset[size_t(q.first)];
    if (q.second >= 0) q.second = subset[size_t(q.second)];
  }
  return quads;
}

/// A part of at least this many triangles becomes an instance; smaller ones
/// deform with the rest (an instance costs a transform and a traversal step).
constexpr size_t kMinInstancedTriangles = 256;

class EmbreeRaycaster final : public Raycaster {
 public:
  EmbreeRaycaster() : device_(shared_device()) {}
  ~EmbreeRaycaster() override { release(); }

  RaycasterKind kind() const override { return RaycasterKind::Embree; }

  void set_rigid_parts(std::vector<int> triangle_part) override { triangle_part_ = std::move(triangle_part); }

  void set_mesh(const Vec3f* vertices, int n_vertices, const std::array<int, 3>* triangles,
                int n_triangles) override {
    detail::validate_mesh(n_vertices, triangles, n_triangles);
    if (!triangle_part_.empty() && triangle_part_.size() != size_t(n_triangles))
      throw Error("ray caster: the rigid parts name " + std::to_string(triangle_part_.size()) +
                  " triangles, the mesh has " + std::to_string(n_triangles));
    for (size_t t = 0; t < triangle_part_.size(); ++t)
      if (triangle_part_[t] < -1)
        throw Error("ray caster: rigid part of triangle " + std::to_string(t) + " is " +
                    std::to_string(triangle_part_[t]) + " (use -1 for a deforming triangle)");
    release();
    RTCDevice dev = device_.get();
    scene_ = rtcNewScene(dev);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_LOW);
    n_vertices_ = n_vertices;
    n_triangles_ = n_triangles;

    // Triangles of large, well-conditioned rigid parts go to instances; the
    // rest, in mesh order (quads pair neighbours), to the refitted geometry.
    std::map<int, std::vector<int>> by_part;  // any part ids, in a fixed order
    for (int t = 0; t < n_triangles; ++t) {
      const int p = triangle_part_.empty() ? -1 : triangle_part_[size_t(t)];
      if (p >= 0) by_part[p].push_back(t);
    }
    std::vector<char> instanced(size_t(n_triangles), 0);
    for (const auto& [id, tris] : by_part)
      if (tris.size() >= kMinInstancedTriangles && add_rigid_part(vertices, triangles, tris))
        for (int t : tris) instanced[size_t(t)] = 1;
    std::vector<int> deforming;
    for (int t = 0; t < n_triangles; ++t)
      if (!instanced[size_t(t)]) deforming.push_back(t);
    if (!deforming.empty() || parts_.empty()) add_deforming(vertices, n_vertices, triangles, deforming);
    if (!parts_.empty()) {  // the deforming corners and each part's reference and probe vertices
      std::vector<char> read(size_t(n_vertices), 0);
      for (int t : deforming)
        for (int c = 0; c < 3; ++c) read[size_t(triangles[t][c])] = 1;
      for (const RigidPart& p : parts_) {
        for (int r : p.ref) read[size_t(r)] = 1;
        read[size_t(p.probe)] = 1;
      }
      for (int i = 0; i < n_vertices; ++i)
        if (read[size_t(i)]) vertices_read_.push_back(i);
    }
    commit_scene();
    check("building the scene");
  }

  void update_vertices(const Vec3f* vertices) override {
    if (!scene_) throw Error("ray caster: update_vertices before set_mesh");
    if (geometry_) {
      copy_vertices(vertices);
      rtcUpdateGeometryBuffer(geometry_, RTC_BUFFER_TYPE_VERTEX, 0);
      rtcCommitGeometry(geometry_);
    }
    for (size_t i = 0; i < parts_.size(); ++i) move_part(parts_[i], int(i), vertices);
    commit_scene();
  }

  bool occluded(const Vec3f& from, const Vec3f& to, float epsilon) const override {
    const Vec3f d = to - from;
    const float dist = d.norm();
    const float tfar = dist - epsilon;
    if (!(tfar > 0.f) || !scene_) return false;
    const Vec3f dir = d / dist;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    ray.org_x = from.x(), ray.org_y = from.y(), ray.org_z = from.z();
    ray.dir_x = dir.x(), ray.dir_y = dir.y(), ray.dir_z = dir.z();
    ray.tnear = 0.f;
    ray.tfar = tfar;
    ray.time = 0.f;
    ray.mask = ~0u;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(scene_, &context, &ray);
    return ray.tfar < 0.f;  // -inf when a hit was found
  }

  RayHit nearest_hit(const Vec3f& o, const Vec3f& dir, float tmax) const override {
    RayHit out;
    if (!scene_) return out;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = o.x(), rh.ray.org_y = o.y(), rh.ray.org_z = o.z();
    rh.ray.dir_x = dir.x(), rh.ray.dir_y = dir.y(), rh.ray.dir_z = dir.z();
    rh.ray.tnear = 0.f;
    rh.ray.tfar = tmax;
    rh.ray.time = 0.f;
    rh.ray.mask = ~0u;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      out.t = rh.ray.tfar;
      // An instance hit names the instance in instID[0]; its quads are the part's.
      const std::vector<QuadPrimitive>& quads =
          rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID ? parts_[part_of_instance_[rh.hit.instID[0]]].quads : quads_;
      // Embree's quad parametrisation: u + v <= 1 on the first half.
      const QuadPrimitive& q = quads[rh.hit.primID];
      out.triangle = (q.second >= 0 && rh.hit.u + rh.hit.v > 1.f) ? q.second : q.first;
    }
    return out;
  }

 private:
  /// A rigid part: a static BVH over its triangles at set_mesh's positions,
  /// placed by the affine map that takes four reference vertices from their
  /// set_mesh positions to their current ones.
  struct RigidPart {
    RTCScene scene = nullptr;
    RTCGeometry instance = nullptr;
    std::vector<QuadPrimitive> quads;
    std::array<int, 4> ref{};   ///< reference vertices (mesh indices)
    Vec3 ref0 = Vec3::Zero();   ///< ref[0] at set_mesh
    Mat3 inv_basis;             ///< inverse of [r1-r0 r2-r0 r3-r0] at set_mesh
    int probe = 0;              ///< a further vertex that must follow the map
    Vec3 probe0 = Vec3::Zero(); ///< its set_mesh position
    double tolerance = 0;       ///< metres
  };

  void commit_scene() {
    // Serially, inside this thread: callers parallelise over frames, and
    // TBB's nested parallel refit on 2 cores is slower than one core's
    // (docs/RESULTS.md, "Capture speed").
    serial_arena_.execute([this] { rtcCommitScene(scene_); });
  }

  void add_deforming(const Vec3f* vertices, int n_vertices, const std::array<int, 3>* triangles,
                     const std::vector<int>& subset) {
    RTCDevice dev = device_.get();
    quads_ = pair_subset(triangles, subset);
    geometry_ = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_QUAD);
    rtcSetGeometryBuildQuality(geometry_, RTC_BUILD_QUALITY_REFIT);
    vertex_buffer_ = static_cast<float*>(rtcSetNewGeometryBuffer(geometry_, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), std::max(n_vertices, 1)));
    const size_t n_quads = std::max<size_t>(quads_.size(), 1);
    auto* index = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geometry_, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT4, 4 * sizeof(unsigned), n_quads));
    check("allocating the mesh buffers");
    for (size_t i = 0; i < quads_.size(); ++i)
      for (int c = 0; c < 4; ++c) index[4 * i + c] = quads_[i].v[c];
    if (quads_.empty()) index[0] = index[1] = index[2] = index[3] = 0;  // degenerate: never hit
    copy_vertices(vertices);
    rtcCommitGeometry(geometry_);
    rtcAttachGeometry(scene_, geometry_);
  }

  /// False when the part's vertices are too flat to fix an affine map.
  bool add_rigid_part(const Vec3f* v, const std::array<int, 3>* triangles, const std::vector<int>& tris) {
    std::vector<int> verts;  // the part's vertices, in order of first use
    std::vector<int> local(size_t(n_vertices_), -1);  // mesh index -> index in verts
    for (int t : tris)
      for (int c = 0; c < 3; ++c) {
        const int i = triangles[t][c];
        if (local[size_t(i)] < 0) local[size_t(i)] = int(verts.size()), verts.push_back(i);
      }
    auto at = [&](int i) -> Vec3 { return v[i].cast<double>(); };
    // Reference tetrahedron: farthest point, farthest from that line, farthest from that plane.
    RigidPart part;
    auto farthest = [&](auto&& distance) {
      int best = verts[0];
      double bd = -1;
      for (int i : verts)
        if (const double d = distance(at(i)); d > bd) bd = d, best = i;
      return best;
    };
    const int r0 = verts[0];
    const int r1 = farthest([&](const Vec3& x) { return (x - at(r0)).squaredNorm(); });
    const Vec3 axis = (at(r1) - at(r0)).normalized();
    const int r2 = farthest([&](const Vec3& x) { return (x - at(r0)).cross(axis).squaredNorm(); });
    const Vec3 normal = (at(r1) - at(r0)).cross(at(r2) - at(r0)).normalized();
    const int r3 = farthest([&](const Vec3& x) { return std::abs((x - at(r0)).dot(normal)); });
    Mat3 basis;
    basis << at(r1) - at(r0), at(r2) - at(r0), at(r3) - at(r0);
    const double extent = (at(r1) - at(r0)).norm();
    if (!(extent > 0) || !(std::abs(basis.determinant()) > 1e-3 * extent * extent * extent)) return false;
    part.ref = {r0, r1, r2, r3};
    part.ref0 = at(r0);
    part.inv_basis = basis.inverse();
    // The probe: far from the references (not one of them), so a deformation shows.
    part.probe = farthest([&](const Vec3& x) {
      for (int r : part.ref)
        if (x == at(r)) return -1.0;
      return (x - at(r0)).squaredNorm() + (x - at(r3)).squaredNorm();
    });
    part.probe0 = at(part.probe);
    // Float skinning round-off is ~1e-6 of the distance; a real deformation far more.
    part.tolerance = 1e-4 * std::max(1.0, extent);

    // Static BVH over the part at set_mesh's positions (local vertex indices).
    RTCDevice dev = device_.get();
    part.quads = pair_subset(triangles, tris);
    part.scene = rtcNewScene(dev);
    rtcSetSceneBuildQuality(part.scene, RTC_BUILD_QUALITY_LOW);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_QUAD);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), verts.size()));
    auto* ib = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT4, 4 * sizeof(unsigned), part.quads.size()));
    check("allocating a rigid part's buffers");
    for (size_t i = 0; i < verts.size(); ++i)
      for (int c = 0; c < 3; ++c) vb[3 * i + size_t(c)] = v[verts[i]][c];
    for (size_t i = 0; i < part.quads.size(); ++i)
      for (int c = 0; c < 4; ++c) ib[4 * i + size_t(c)] = unsigned(local[part.quads[i].v[size_t(c)]]);
    rtcCommitGeometry(g);
    rtcAttachGeometry(part.scene, g);
    rtcReleaseGeometry(g);
    serial_arena_.execute([&] { rtcCommitScene(part.scene); });

    part.instance = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(part.instance, part.scene);
    const float identity[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    rtcSetGeometryTransform(part.instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, identity);
    rtcCommitGeometry(part.instance);
    const unsigned id = rtcAttachGeometry(scene_, part.instance);
    if (part_of_instance_.size() <= id) part_of_instance_.resize(id + 1, 0);
    part_of_instance_[id] = parts_.size();
    parts_.push_back(std::move(part));
    check("building a rigid part");
    return true;
  }

  void move_part(const RigidPart& p, int index, const Vec3f* v) const {
    auto at = [&](int i) -> Vec3 { return v[i].cast<double>(); };
    Mat3 now;
    now << at(p.ref[1]) - at(p.ref[0]), at(p.ref[2]) - at(p.ref[0]), at(p.ref[3]) - at(p.ref[0]);
    const Mat3 A = now * p.inv_basis;
    const Vec3 t = at(p.ref[0]) - A * p.ref0;
    const double off = (A * p.probe0 + t - at(p.probe)).norm();
    if (!(off <= p.tolerance))
      throw Error("ray caster: rigid part " + std::to_string(index) + " did not move rigidly (vertex " +
                  std::to_string(p.probe) + " is " + std::to_string(off) + " m off its part's motion)");
    float m[12];
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) m[3 * c + r] = float(A(r, c));
    for (int r = 0; r < 3; ++r) m[9 + r] = float(t[r]);
    rtcSetGeometryTransform(p.instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m);
    rtcCommitGeometry(p.instance);
  }

  void copy_vertices(const Vec3f* v) {
    static_assert(sizeof(Vec3f) == 3 * sizeof(float));
    if (n_vertices_ > 0) std::memcpy(vertex_buffer_, v->data(), sizeof(float) * 3 * size_t(n_vertices_));
    else vertex_buffer_[0] = vertex_buffer_[1] = vertex_buffer_[2] = 0.f;
  }
  void check(const char* what) const {
    const RTCError e = rtcGetDeviceError(device_.get());
    if (e != RTC_ERROR_NONE) throw Error(std::string("Embree error while ") + what + ": " + embree_error_name(e));
  }
  void release() {
    if (geometry_) rtcReleaseGeometry(geometry_);
    for (RigidPart& p : parts_) {
      if (p.instance) rtcReleaseGeometry(p.instance);
      if (p.scene) rtcReleaseScene(p.scene);
    }
    if (scene_) rtcReleaseScene(scene_);
    parts_.clear();
    part_of_instance_.clear();
    vertices_read_.clear();
    quads_.clear();
    geometry_ = nullptr;
    scene_ = nullptr;
    vertex_buffer_ = nullptr;
  }

  std::shared_ptr<RTCDeviceTy> device_;
  tbb::task_arena serial_arena_{1};
  std::vector<int> triangle_part_;
  RTCScene scene_ = nullptr;
  RTCGeometry geometry_ = nullptr;  ///< the deforming triangles (nullptr when every one is in a part)
  float* vertex_buffer_ = nullptr;
  std::vector<QuadPrimitive> quads_;
  std::vector<RigidPart> parts_;
  std::vector<size_t> part_of_instance_;  ///< geometry id in scene_ -> parts_ index
};

}  // namespace

namespace detail {
std::unique_ptr<Raycaster> make_embree_raycaster() { return std::make_unique<EmbreeRaycaster>(); }
}  // namespace detail
}  // namespace omc

#else  // no Embree in this build

namespace omc::detail {
std::unique_ptr<Raycaster> make_embree_raycaster() { return nullptr; }
}  // namespace omc::detail

#endif
