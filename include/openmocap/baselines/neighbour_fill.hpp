#pragma once
// Neighbour fill (the LocalMoCap / RoMo family, the part before their
// per-frame network): occluded markers from the visible markers of the same
// rigid segment, then short gaps by temporal interpolation.
//
// Segments: the markers riding on the same bone of a calibrated subject
// (SubjectModel::marker_bone); their rest configuration is their offsets in
// that bone's frame. Per frame and segment with occluded markers:
//   - >= 3 visible markers: Kabsch (rest offsets -> visible) places the
//     occluded ones (rule Rigid), unless the fit's RMS exceeds max_rigid_rms_m
//     (the segment is not moving rigidly: a shifted or mislabelled marker);
//   - exactly 2 visible and a segment orientation from an earlier frame:
//     that orientation, turned by the smallest rotation taking its
//     predicted pair direction onto the observed one, translated onto the
//     pair's centroid (rule RigidPrevious);
// then, per marker, inside a gap bounded by observed samples, a run of at
// most max_gap_frames frames still unfilled is interpolated between the
// filled samples around it (rule Interpolated), linearly
// or by a cubic Hermite spline with finite-difference tangents (both exact on
// linear motion). Whatever is left (long gaps, gaps at the ends, never-seen
// markers) holds the nearest filled sample in time (rule Held) or, when the
// marker is never observed or filled, stays unfilled (rule Unfilled,
// position zero and filled = 0: never a magic value).
#include <cstdint>
#include <span>
#include <vector>

#include "openmocap/baselines/subject.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"

namespace omc {

enum class FillRule : std::uint8_t { Observed = 0, Rigid = 1, RigidPrevious = 2, Interpolated = 3, Held = 4, Unfilled = 5 };
const char* fill_rule_name(FillRule r);

struct NeighbourFillOptions {
  bool rigid = true;                ///< the rigid-body fill
  bool two_marker_previous = true;  ///< rule RigidPrevious
  /// A Kabsch fit worse than this on its visible markers is rejected.
  double max_rigid_rms_m = 0.02;
  /// Longest run of unfilled frames that is interpolated (0: none).
  int max_gap_frames = 30;
  enum class Interpolation { Linear, CubicHermite };
  Interpolation interpolation = Interpolation::CubicHermite;
  /// Fill what is left by holding the nearest filled sample.
  bool hold = true;
};

struct NeighbourFillResult {
  int frames = 0, markers = 0;
  std::vector<Vec3> positions;          ///< frames * K (observed where visible)
  std::vector<std::uint8_t> filled;     ///< frames * K: 1 observed or filled
  std::vector<FillRule> rule;           ///< frames * K
  /// Samples per rule (index = FillRule).
  std::int64_t count[6] = {0, 0, 0, 0, 0, 0};
  double seconds = 0.0;
  Json counts_json() const;
};

/// `positions`, `visible` frames * K in the subject's marker order (0 or
/// non-finite = missing). Throws omc::Error when sizes disagree.
NeighbourFillResult neighbour_fill(const SubjectModel& subject, int frames, std::span<const Vec3> positions,
                                   std::span<const std::uint8_t> visible, const NeighbourFillOptions& options = {});

}  // namespace omc
