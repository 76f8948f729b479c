#include "openmocap/solver/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "openmocap/core/error.hpp"
#include "openmocap/core/json_number.hpp"
#include "openmocap/core/rotation.hpp"

namespace omc {

std::vector<bool> non_leaf_joints(std::span<const int> parents) {
  std::vector<bool> nl(parents.size(), false);
  for (int p : parents)
    if (p >= 0 && p < static_cast<int>(parents.size())) nl[p] = true;
  return nl;
}

double joint_position_error_cm(std::span<const Vec3> pred, std::span<const Vec3> gt) {
  if (pred.size() != gt.size()) throw Error("JPE: predicted and true joints differ in count");
  if (pred.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (size_t j = 0; j < pred.size(); ++j) s += (pred[j] - gt[j]).norm();
  return 100.0 * s / static_cast<double>(pred.size());
}

double rotation_error_deg(const Mat3& pred, const Mat3& gt) {
  double c = ((pred.transpose() * gt).trace() - 1.0) / 2.0;
  return rad2deg(std::acos(std::clamp(c, -1.0, 1.0)));
}

double joint_orientation_error_deg(std::span<const Mat3> pred, std::span<const Mat3> gt,
                                   std::span<const int> parents) {
  if (pred.size() != gt.size() || pred.size() != parents.size())
    throw Error("JOE: predicted, true rotations and parents differ in count");
  auto nl = non_leaf_joints(parents);
  double s = 0;
  int n = 0;
  for (size_t j = 0; j < pred.size(); ++j)
    if (nl[j]) {
      s += rotation_error_deg(pred[j], gt[j]);
      ++n;
    }
  return n ? s / n : std::numeric_limits<double>::quiet_NaN();
}

MetricsAccumulator::MetricsAccumulator(std::vector<int> parents)
    : parents_(std::move(parents)), non_leaf_(non_leaf_joints(parents_)) {}

void MetricsAccumulator::add_frame(const Vec3* jp, const Vec3* jg, const Mat3* rp, const Mat3* rg,
                                   const Vec3* mp, const Vec3* mg, const std::uint8_t* visible,
                                   int K) {
  const int J = static_cast<int>(parents_.size());
  ++frames_;
  if (jp && jg)
    for (int j = 0; j < J; ++j) {
      jpe_sum_ += 100.0 * (jp[j] - jg[j]).norm();
      ++jpe_n_;
    }
  if (rp && rg)
    for (int j = 0; j < J; ++j)
      if (non_leaf_[j]) {
        joe_sum_ += rotation_error_deg(rp[j], rg[j]);
        ++joe_n_;
      }
  if (mp && mg)
    for (int k = 0; k < K; ++k) {
      double e = 100.0 * (mp[k] - mg[k]).norm();
      if (visible && !visible[k]) {
        mocc_sum_ += e;
        ++mocc_n_;
      } else {
        mvis_sum_ += e;
        ++mvis_n_;
      }
    }
}

void MetricsAccumulator::merge(const MetricsAccumulator& o) {
  jpe_sum_ += o.jpe_sum_;
  joe_sum_ += o.joe_sum_;
  mocc_sum_ += o.mocc_sum_;
  mvis_sum_ += o.mvis_sum_;
  jpe_n_ += o.jpe_n_;
  joe_n_ += o.joe_n_;
  mocc_n_ += o.mocc_n_;
  mvis_n_ += o.mvis_n_;
  frames_ += o.frames_;
}

MetricsAccumulator::Result MetricsAccumulator::result() const {
  auto mean = [](double s, std::int64_t n) {
    return n ? s / static_cast<double>(n) : std::numeric_limits<double>::quiet_NaN();
  };
  return {mean(jpe_sum_, jpe_n_), mean(joe_sum_, joe_n_), mean(mocc_sum_, mocc_n_),
          mean(mvis_sum_, mvis_n_), frames_};
}

Json MetricsAccumulator::Result::to_json() const {
  return Json{{"jpe_cm", json_number_or_null(jpe_cm)},
              {"joe_deg", json_number_or_null(joe_deg)},
              {"marker_occluded_cm", json_number_or_null(marker_occluded_cm)},
              {"marker_visible_cm", json_number_or_null(marker_visible_cm)},
              {"frames", frames}};
}

}  // namespace omc
