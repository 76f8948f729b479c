// Embree 3 ray caster. The body deforms every frame, so the BVH is refitted,
// not rebuilt: the scene is RTC_SCENE_FLAG_DYNAMIC with
// RTC_BUILD_QUALITY_LOW and the triangle geometry RTC_BUILD_QUALITY_REFIT —
// the only combination that refits in Embree 3.13 (every other one rebuilds,
// 20-40x slower; ARCHITECTURE.md, measured facts). Per frame:
// rtcUpdateGeometryBuffer + rtcCommitGeometry + rtcCommitScene. Occlusion
// uses rtcOccluded1 with tfar = distance - epsilon.
#include <memory>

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
    geometry_ = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geometry_, RTC_BUILD_QUALITY_REFIT);
    vertex_buffer_ = static_cast<float*>(rtcSetNewGeometryBuffer(geometry_, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), std::max(n_vertices, 1)));
    auto* index = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry_, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(unsigned), std::max(n_triangles, 1)));
    check("allocating the mesh buffers");
    for (int i = 0; i < n_triangles; ++i)
      for (int c = 0; c < 3; ++c) index[3 * i + c] = static_cast<unsigned>(triangles[i][c]);
    if (n_triangles == 0) index[0] = index[1] = index[2] = 0;  // degenerate: never hit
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
      out.triangle = static_cast<int>(rh.hit.primID);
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
