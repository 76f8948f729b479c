#include "openmocap/skeleton/retarget.hpp"

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/joint_names.hpp"

namespace omc {
namespace {
double chain_length(const Skeleton& s, const std::vector<std::string>& canon, const std::string& from,
                    const std::string& to) {
  int a = -1, b = -1;
  for (int j = 0; j < s.size(); ++j) {
    if (canon[j] == from) a = j;
    if (canon[j] == to) b = j;
  }
  if (a < 0 || b < 0) return 0.0;
  double len = 0;
  for (int j = b; j != a; j = s.parent(j)) {
    if (j < 0) return 0.0;
    len += s.offset(j).norm();
  }
  return len;
}
}  // namespace

double leg_length(const Skeleton& skeleton) {
  auto canon = canonical_joint_names(skeleton.names());
  double l = chain_length(skeleton, canon, "LeftUpLeg", "LeftFoot");
  if (l == 0) l = chain_length(skeleton, canon, "RightUpLeg", "RightFoot");
  return l;
}

Motion retarget(const Motion& src_motion, const Skeleton& source, const Skeleton& target,
                const RetargetOptions& options, RetargetSummary* summary) {
  if (src_motion.joints != source.size()) throw Error("retarget: motion and source skeleton differ in joint count");
  auto src_canon = canonical_joint_names(source.names());
  auto dst_canon = canonical_joint_names(target.names());
  std::vector<int> src_of(target.size(), -1);
  RetargetSummary sum;
  for (int j = 0; j < target.size(); ++j) {
    for (int i = 0; i < source.size(); ++i)
      if (src_canon[i] == dst_canon[j]) src_of[j] = i;
    if (src_of[j] >= 0) ++sum.matched_joints;
    else sum.unmatched_target_joints.push_back(target.name(j));
  }
  if (src_of[0] < 0) src_of[0] = 0;  // roots always correspond

  double scale = 1.0;
  if (options.scale_root_by_leg_length) {
    const double ls = leg_length(source), lt = leg_length(target);
    if (ls > 0 && lt > 0) scale = lt / ls;
  }
  sum.root_scale = scale;

  Motion out = Motion::identity(src_motion.frames, target.size(), src_motion.fps);
  for (int f = 0; f < src_motion.frames; ++f) {
    for (int j = 0; j < target.size(); ++j)
      if (src_of[j] >= 0) out.rotation(f, j) = src_motion.rotation(f, src_of[j]);
    out.root_positions[f] = src_motion.root_positions[f] * scale;
  }
  if (std::isfinite(options.target_rest_root_height) && out.frames > 0) {
    // Foot joints of the target (canonical names).
    std::vector<int> feet;
    for (int j = 0; j < target.size(); ++j)
      if (dst_canon[j] == "LeftFoot" || dst_canon[j] == "LeftToeBase" || dst_canon[j] == "RightFoot" ||
          dst_canon[j] == "RightToeBase")
        feet.push_back(j);
    if (!feet.empty()) {
      const auto rest = target.rest_positions();  // root at origin
      double rest_foot = 1e9;
      for (int j : feet) rest_foot = std::min(rest_foot, rest[j].z());
      const double target_contact = options.target_rest_root_height + rest_foot;
      std::vector<double> lows;
      Pose pose;
      const int step = std::max(1, out.frames / 400);  // enough frames for a percentile
      for (int f = 0; f < out.frames; f += step) {
        forward_kinematics(target, out, f, pose);
        double low = 1e9;
        for (int j : feet) low = std::min(low, pose.positions[j].z());
        lows.push_back(low);
      }
      auto k = lows.begin() + static_cast<long>(lows.size() / 10);
      std::nth_element(lows.begin(), k, lows.end());
      sum.ground_shift = target_contact - *k;
      for (auto& r : out.root_positions) r.z() += sum.ground_shift;
    }
  }
  if (summary) *summary = std::move(sum);
  return out;
}

}  // namespace omc
