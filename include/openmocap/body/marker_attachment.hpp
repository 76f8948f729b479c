#pragma once
// Marker attachment: puts the markers of a MarkerLayout on the rest surface
// of a BodyInstance (a triangle, barycentric weights and a normal offset),
// binds them to the skeleton, and skins them per frame.
//
// Placement of one marker (docs/FORMATS.md "## Marker placement"): the
// anchor is lerp(rest joint `at`, rest joint `toward`, t) + shift * (body
// height / 1.75 m); a ray from the anchor along `dir` is cast against every
// rest triangle (Möller–Trumbore, both faces); the outermost skin along the
// ray is where it leaves the first stretch of body it crosses (hits sorted by
// distance with an inside-depth count, since a body may be a union of
// overlapping closed surfaces; the first exit to the outside that is followed
// by more than 3 cm * height/1.75 m of air: a medial knee ray must not jump to
// the other leg); the marker is that
// surface point lifted by `normal_offset` along the interpolated rest normal.
// Runs once per body.
#include <cstdint>
#include <string>
#include <vector>

#include "openmocap/body/body.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/markers/marker_layout.hpp"

namespace omc {

struct MarkerAttachmentOptions {
  /// Distance of the marker centre from the skin (ball radius + base), metres.
  float normal_offset = 0.0095f;
  /// Placement jitter along the surface: standard deviation in metres of a
  /// tangential offset of the ray origin (the ray is re-cast). 0 = none.
  double jitter_m = 0.0;
  /// Seed of the jitter (same seed, same placement).
  std::uint64_t seed = 0;
};

struct AttachedMarker {
  std::string name;
  SurfacePoint point;   ///< triangle, barycentric, normal offset
  PointBinding binding; ///< bind_point(body, point)
  int dominant_joint = 0;  ///< the binding's largest weight
  Vec3 rest_position = Vec3::Zero();  ///< rest_point(body, point)
};

/// Attaches every marker of `layout` (layout order). Throws omc::Error when
/// a landmark names a joint the body lacks (naming layout, marker and joint)
/// or when a marker's ray hits no triangle (naming the marker).
std::vector<AttachedMarker> attach_markers(const BodyInstance& body, const MarkerLayout& layout,
                                           const MarkerAttachmentOptions& options = {});

/// World positions of the markers for the pose whose joint matrices are in
/// ws (compute_skinning_matrices first). `out` is resized to markers.size().
void skin_markers(const std::vector<AttachedMarker>& markers, const SkinWorkspace& ws,
                  std::vector<Vec3>& out);

/// Anchor point and unit direction of a marker's ray on this body (no jitter).
/// Throws like attach_markers.
struct MarkerRay {
  Vec3 origin = Vec3::Zero();
  Vec3 dir = Vec3::UnitZ();
};
MarkerRay marker_ray(const BodyInstance& body, const MarkerLayout& layout, int marker);

}  // namespace omc
