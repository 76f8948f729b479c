#pragma once
// Robust centring of a marker frame and the rigid alignment of predicted
// reference markers onto the T-pose reference markers.
#include <cstdint>
#include <span>

#include "openmocap/core/rigid.hpp"
#include "openmocap/core/types.hpp"

namespace omc {

/// True when the marker is usable input: flagged visible and finite.
inline bool marker_usable(const Vec3f& m, std::uint8_t visible) {
  return visible != 0 && m.allFinite();
}

/// Per-axis median of the usable markers (mean of the two middle values for
/// an even count, as numpy.median). Returns the number of usable markers;
/// centre = 0 when there are none. `scratch` needs room for K doubles.
int robust_centre(const Vec3f* markers, const std::uint8_t* visible, int K, Vec3& centre,
                  double* scratch);
/// Same, allocating its scratch.
int robust_centre(const Vec3f* markers, const std::uint8_t* visible, int K, Vec3& centre);
/// Per-axis median of all points (used to centre the rest markers).
Vec3 median_centre(std::span<const Vec3> points);

/// Kabsch from the predicted reference markers (world frame) to the T-pose
/// reference markers: aligned = T * world. `predicted` holds all K markers;
/// `reference_indices` picks the R reference markers; `target` holds R points.
RigidTransform align_to_reference(std::span<const Vec3> predicted,
                                  std::span<const int> reference_indices,
                                  std::span<const Vec3> target);

}  // namespace omc
