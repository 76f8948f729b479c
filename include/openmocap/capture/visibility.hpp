#pragma once
// Which markers the rig sees, frame by frame: a marker is seen by a camera
// when it is inside the camera's frustum and range (CameraView::sees) and
// the ray from the camera to it hits no triangle of the body closer than the
// marker (Raycaster::occluded with VisibilityOptions::epsilon). A marker is
// visible when at least min_cameras cameras see it.
#include <cstdint>
#include <string>
#include <vector>

#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/capture/camera_rig.hpp"
#include "openmocap/capture/raycaster.hpp"
#include "openmocap/skeleton/motion.hpp"

namespace omc {

/// Sets the ray caster's mesh to the body skinned by `ws` (the first frame
/// of a sequence), with the body's rigid parts declared
/// (BodyInstance::triangle_rigid_joint); later frames then need only
/// raycaster.update_vertices(ws.vertices.data()).
void set_body_mesh(Raycaster& raycaster, const BodyInstance& body, const SkinWorkspace& ws);

/// One frame of a sequence, after compute_skinning_matrices: the first
/// frame skins every vertex and sets the mesh (set_body_mesh); later frames
/// skin only the vertices the ray caster reads (Raycaster::vertices_read)
/// and update it. ws.vertices is then only partly current.
void track_body_mesh(Raycaster& raycaster, const BodyInstance& body, SkinWorkspace& ws, bool first_frame);

struct VisibilityOptions {
  /// Cameras that must see a marker for it to count as visible (optical
  /// systems triangulate from 2 or more).
  int min_cameras = 2;
  /// Metres: a hit closer to the camera than (marker distance - epsilon)
  /// hides the marker. 1 mm: far below the 9.5 mm gap between a marker
  /// centre and its skin, so a ray that grazes the marker's own skin patch
  /// near the marker does not hide it, and far above float round-off at
  /// camera distances (~1 um at 10 m).
  float epsilon = 1e-3f;
  /// false: stop testing a marker's cameras once its verdict is known
  /// (camera_counts are then lower bounds, capped at min_cameras when
  /// visible). true: cast every ray, camera_counts are exact.
  bool count_all_cameras = false;
};

/// Ray statistics (summed over calls when passed repeatedly).
struct VisibilityStats {
  std::int64_t markers = 0;
  std::int64_t frustum_tests = 0;  ///< camera/marker pairs considered
  std::int64_t rays = 0;           ///< occlusion rays cast
  std::int64_t occluded_rays = 0;
  void add(const VisibilityStats& o) {
    markers += o.markers, frustum_tests += o.frustum_tests, rays += o.rays, occluded_rays += o.occluded_rays;
  }
};

/// One frame. `raycaster` must hold this frame's mesh. visible[k] = 0/1;
/// camera_counts (may be null) gets the cameras that saw marker k (see
/// count_all_cameras), saturated at 255.
void compute_visibility(const CameraRig& rig, const Raycaster& raycaster, const Vec3* markers, int n_markers,
                        const VisibilityOptions& options, std::uint8_t* visible, std::uint8_t* camera_counts,
                        VisibilityStats* stats = nullptr);
/// Same with float marker positions.
void compute_visibility(const CameraRig& rig, const Raycaster& raycaster, const Vec3f* markers, int n_markers,
                        const VisibilityOptions& options, std::uint8_t* visible, std::uint8_t* camera_counts,
                        VisibilityStats* stats = nullptr);

/// Per-camera verdict of one marker: 0 outside the frustum or range, 1 seen,
/// 2 in view but occluded by the body.
std::uint8_t camera_marker_state(const CameraView& view, const Raycaster& raycaster, const Vec3f& marker,
                                 float epsilon);

struct SequenceVisibilityOptions {
  RaycasterKind raycaster = RaycasterKind::Embree;
  VisibilityOptions visibility;
  /// Frames per parallel work item; each item owns a raycaster and a skin
  /// workspace (ARCHITECTURE.md: parallelise over frame blocks, not inside a
  /// frame). The first frame of an item builds the BVH, later ones refit.
  int block_frames = 256;
  /// Also return the skinned marker positions (F x K).
  bool keep_markers = true;
  /// Run on the calling thread only (deterministic timing baselines).
  bool serial = false;
};

struct SequenceVisibility {
  int frames = 0;
  int markers = 0;
  std::vector<std::uint8_t> visible;        ///< F x K
  std::vector<std::uint8_t> camera_counts;  ///< F x K
  std::vector<Vec3f> positions;             ///< F x K world marker positions (keep_markers)
  VisibilityStats stats;
  double seconds = 0;  ///< wall time of the whole call
};

/// The whole generator for one motion: per frame, forward kinematics of
/// `motion` (a motion of body.skeleton, e.g. retargeted), skinning of the
/// mesh and the markers, BVH refit and the visibility rays.
SequenceVisibility compute_sequence_visibility(const BodyInstance& body, const std::vector<AttachedMarker>& markers,
                                               const Motion& motion, const CameraRig& rig,
                                               const SequenceVisibilityOptions& options = {});

}  // namespace omc
