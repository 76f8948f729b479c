// Embree 3 ray caster. The body deforms every frame, so the BVH is refitted,
// not rebuilt: the scene is RTC_SCENE_FLAG_DYNAMIC with
// RTC_BUILD_QUALITY_LOW and the triangle geometry RTC_BUILD_QUALITY_REFIT —
// the only combination that refits in Embree 3.13 (every other one rebuilds,
// 20-40x slower; ARCHITECTURE.md, measured facts). Per frame:
// rtcUpdateGeometryBuffer + rtcCommitGeometry + rtcCommitScene. Occlusion
// uses rtcOccluded1 with tfar = distance - epsilon.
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

#include <cmath>
#include <cstdlib>
#include <cstring>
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

class EmbreeRaycaster final : public Raycaster {
 public:
  EmbreeRaycaster() : device_(shared_device()) {}
  ~EmbreeRaycaster() override { release(); }

  RaycasterKind kind() const override { return RaycasterKind::Embree; }

  void set_mesh(const Vec3f* vertices, int n_vertices, const std::array<int, 3>* triangles,
                int n_triangles) override {
    detail::validate_mesh(n_vertices, triangles, n_triangles);
    release();
    RTCDevice dev = device_.get();
    scene_ = rtcNewScene(dev);
    rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_LOW);
    quads_ = pair_triangles(triangles, n_triangles);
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
    n_vertices_ = n_vertices;
    n_triangles_ = n_triangles;
    copy_vertices(vertices);
    rtcCommitGeometry(geometry_);
    rtcAttachGeometry(scene_, geometry_);
    rtcCommitScene(scene_);
    check("building the scene");
  }

  void update_vertices(const Vec3f* vertices) override {
    if (!scene_) throw Error("ray caster: update_vertices before set_mesh");
    copy_vertices(vertices);
    rtcUpdateGeometryBuffer(geometry_, RTC_BUFFER_TYPE_VERTEX, 0);
    rtcCommitGeometry(geometry_);
    rtcCommitScene(scene_);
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
      // Embree's quad parametrisation: u + v <= 1 on the first half.
      const QuadPrimitive& q = quads_[rh.hit.primID];
      out.triangle = (q.second >= 0 && rh.hit.u + rh.hit.v > 1.f) ? q.second : q.first;
    }
    return out;
  }

 private:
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
    if (scene_) rtcReleaseScene(scene_);
    geometry_ = nullptr;
    scene_ = nullptr;
    vertex_buffer_ = nullptr;
  }

  std::shared_ptr<RTCDeviceTy> device_;
  RTCScene scene_ = nullptr;
  RTCGeometry geometry_ = nullptr;
  float* vertex_buffer_ = nullptr;
  std::vector<QuadPrimitive> quads_;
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
