#pragma once
// Evaluation metrics (ARCHITECTURE.md "Metrics"): JPE (cm), JOE (deg, non-leaf
// joints only), marker error (cm) over occluded and over visible markers.
#include <cstdint>
#include <span>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"

namespace omc {

/// True for joints that have at least one child (JOE is averaged over these).
std::vector<bool> non_leaf_joints(std::span<const int> parents);

/// Mean |p_pred - p_gt| over the joints of one frame, in cm (inputs in metres).
double joint_position_error_cm(std::span<const Vec3> pred, std::span<const Vec3> gt);
/// Geodesic angle acos((trace(R_pred^T R_gt) - 1) / 2) in degrees, clamped.
double rotation_error_deg(const Mat3& pred, const Mat3& gt);
/// Mean rotation_error_deg over the non-leaf joints of one frame.
double joint_orientation_error_deg(std::span<const Mat3> pred, std::span<const Mat3> gt,
                                   std::span<const int> parents);

/// Sums over many frames; result() gives the means (NaN where nothing was added).
class MetricsAccumulator {
 public:
  explicit MetricsAccumulator(std::vector<int> parents);

  /// One frame. Any pointer may be null to skip that metric. `visible` (K)
  /// splits the marker error into occluded (0) and visible (1) markers.
  void add_frame(const Vec3* joints_pred, const Vec3* joints_gt, const Mat3* rot_pred,
                 const Mat3* rot_gt, const Vec3* markers_pred, const Vec3* markers_gt,
                 const std::uint8_t* visible, int K);
  void merge(const MetricsAccumulator& other);

  struct Result {
    double jpe_cm, joe_deg, marker_occluded_cm, marker_visible_cm;
    std::int64_t frames;
    Json to_json() const;
  };
  Result result() const;

 private:
  std::vector<int> parents_;
  std::vector<bool> non_leaf_;
  double jpe_sum_ = 0, joe_sum_ = 0, mocc_sum_ = 0, mvis_sum_ = 0;
  std::int64_t jpe_n_ = 0, joe_n_ = 0, mocc_n_ = 0, mvis_n_ = 0, frames_ = 0;
};

}  // namespace omc
