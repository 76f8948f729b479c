#pragma once
// Virtual infrared cameras of the capture simulator and rigs of them
// (docs/FORMATS.md "## Camera rig JSON").
//
// Camera frame (OpenCV convention): +Z is the viewing direction, +X points
// to the right of the image and +Y down it. `orientation` maps camera
// coordinates to world coordinates (its columns are the camera's right,
// down and forward axes in the world), so p_cam = R^T (p_world - position).
//
// A camera sees a point when it lies inside the pyramid of its horizontal
// and vertical field of view (|x/z| <= tan(hfov/2), |y/z| <= tan(vfov/2),
// z > 0) and its Euclidean distance to the camera is inside [near_m, far_m]
// (the working range of an infrared strobe camera). Occlusion by the body is
// a separate test (raycaster.hpp, visibility.hpp).
//
// World: metres, Z up, the capture volume centred at the origin on the floor.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/core/types.hpp"

namespace omc {

struct BodyInstance;

struct Camera {
  std::string name;
  Vec3 position = Vec3::Zero();
  Mat3 orientation = Mat3::Identity();  ///< camera to world; columns = right, down, forward
  double hfov_deg = 60.0;
  double vfov_deg = 46.0;
  double near_m = 0.3;
  double far_m = 12.0;

  Vec3 forward() const { return orientation.col(2); }
  /// Inside the frustum and the range (exact, double precision).
  bool sees(const Vec3& p) const;

  /// A camera at `position` aimed at `target`, with the image's up as close
  /// to `up` as possible. Throws omc::Error when target == position or the
  /// view direction is parallel to `up`.
  static Camera look_at(std::string name, const Vec3& position, const Vec3& target,
                        const Vec3& up = Vec3::UnitZ());
  /// Throws omc::Error naming the camera for a non-orthonormal orientation
  /// (or a reflection), a field of view outside (0, 180) degrees, or a range
  /// with near < 0 or far <= near.
  void check() const;
};

/// The same camera prepared for the per-frame loop (float, tangents cached).
struct CameraView {
  Vec3f position;
  Eigen::Matrix3f world_to_camera;  ///< orientation^T
  float tan_half_h = 0, tan_half_v = 0;
  float near2 = 0, far2 = 0;  ///< squared range
  bool sees(const Vec3f& p) const {
    const Vec3f d = p - position;
    const float r2 = d.squaredNorm();
    if (r2 < near2 || r2 > far2) return false;
    const Vec3f c = world_to_camera * d;
    return c.z() > 0.f && std::abs(c.x()) <= tan_half_h * c.z() && std::abs(c.y()) <= tan_half_v * c.z();
  }
};

/// Axis-aligned capture volume (metres). Default: 4 m x 4 m on the floor,
/// 2.5 m high, centred at the origin.
struct CaptureVolume {
  Vec3 min{-2.0, -2.0, 0.0};
  Vec3 max{2.0, 2.0, 2.5};
  Vec3 center() const { return 0.5 * (min + max); }
};

/// Ranges that CameraRig::random draws from (uniform unless noted). Cameras
/// stand on a ring around the volume centre, at evenly spaced azimuths plus
/// jitter, each aimed at a random point of the central target box.
struct RandomRigOptions {
  int min_cameras = 4;                 ///< number of cameras, uniform integer in [min, max]
  int max_cameras = 16;
  double radius_min_m = 3.0;           ///< horizontal distance from the volume centre
  double radius_max_m = 5.0;
  double height_min_m = 0.5;           ///< camera height above the floor
  double height_max_m = 3.5;
  double azimuth_jitter_deg = 15.0;    ///< +- around the evenly spaced azimuth
  Vec3 target_min{-1.0, -1.0, 0.3};    ///< look-at point box
  Vec3 target_max{1.0, 1.0, 1.5};
  double hfov_min_deg = 45.0;
  double hfov_max_deg = 75.0;
  double aspect_min = 1.25;            ///< image aspect tan(hfov/2) / tan(vfov/2)
  double aspect_max = 1.78;
  double near_m = 0.3;
  double far_min_m = 8.0;
  double far_max_m = 15.0;
  CaptureVolume volume;
};

/// A set of cameras; immutable once built, shared between threads.
class CameraRig {
 public:
  CameraRig() = default;
  /// Checks every camera (Camera::check) and prepares the views.
  explicit CameraRig(std::vector<Camera> cameras, std::string name = {}, CaptureVolume volume = {});

  /// Reads a rig JSON file; throws omc::Error naming the file, camera and key.
  static CameraRig load(const std::filesystem::path& path);
  static CameraRig from_json_text(const std::string& text, const std::string& file = "<json>");
  /// A preset of assets/rigs/ ("ring8", "ring12", "ring16", "sparse4",
  /// "sparse6"), or a path to a rig file. Throws listing the presets.
  static CameraRig preset(const std::string& name_or_path);
  static std::vector<std::string> preset_names();
  /// Deterministic (same options and seed, same rig on every platform).
  static CameraRig random(const RandomRigOptions& options, std::uint64_t seed);
  /// `n` cameras evenly around the volume centre at `radius_m`, alternating
  /// between heights `low_m` and `high_m` (one ring at each height, the high
  /// one rotated by half a step), aimed at (0, 0, target_z_m). The presets
  /// ringN are ring(N, 4.0, 1.6, 2.8, 1.0) with hfov 60, vfov 46, range 0.3-12.
  static CameraRig ring(int n, double radius_m = 4.0, double low_m = 1.6, double high_m = 2.8,
                        double target_z_m = 1.0, const Camera& lens = {});

  void save(const std::filesystem::path& path) const;
  std::string to_json_text() const;

  /// Warnings (empty = fine) for a plausible but suspicious rig: a camera
  /// inside the body (when given; rest pose, parity of ray crossings), one
  /// that sees no point of the capture volume (looks away, or out of range),
  /// one below the floor, duplicate names, fewer than 2 cameras.
  std::vector<std::string> validate(const BodyInstance* body = nullptr) const;

  const std::string& name() const { return name_; }
  const CaptureVolume& volume() const { return volume_; }
  int size() const { return static_cast<int>(cameras_.size()); }
  const std::vector<Camera>& cameras() const { return cameras_; }
  const Camera& camera(int i) const { return cameras_.at(i); }
  const std::vector<CameraView>& views() const { return views_; }

 private:
  std::string name_;
  CaptureVolume volume_;
  std::vector<Camera> cameras_;
  std::vector<CameraView> views_;
};

}  // namespace omc
