#include "openmocap/skeleton/pose_jitter.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <fmt/format.h>

#include "openmocap/core/error.hpp"
#include "openmocap/core/random.hpp"

namespace omc {
namespace {

struct Sinusoid {
  double omega = 0, phase = 0;
};

bool is_moving(const Motion& m, int j, double threshold_rad) {
  const Quat& first = m.rotation(0, j);
  for (int f = 1; f < m.frames; ++f)
    if (first.angularDistance(m.rotation(f, j)) > threshold_rad) return true;
  return false;
}

}  // namespace

Motion jitter_pose(const Motion& motion, const PoseJitterOptions& o) {
  if (!std::isfinite(o.amplitude_deg) || o.amplitude_deg < 0)
    throw Error(fmt::format("pose jitter: amplitude {} deg must be finite and >= 0", o.amplitude_deg));
  if (o.amplitude_deg == 0 || motion.frames == 0) return motion;
  if (!(o.min_period_s > 0 && o.min_period_s <= o.max_period_s && std::isfinite(o.max_period_s)))
    throw Error(fmt::format("pose jitter: period range [{}, {}] s must satisfy 0 < min <= max", o.min_period_s,
                            o.max_period_s));
  if (o.components < 1) throw Error(fmt::format("pose jitter: components {} must be >= 1", o.components));
  if (!(motion.fps > 0)) throw Error(fmt::format("pose jitter: motion fps {} must be > 0", motion.fps));

  Motion out = motion;
  std::mt19937_64 rng(o.seed);
  const double deg = std::numbers::pi / 180.0;
  // A sum of C unit sinusoids with independent phases has variance C / 2.
  const double scale = o.amplitude_deg * deg * std::sqrt(2.0 / o.components);
  const double threshold = o.moving_threshold_deg * deg;
  std::vector<Sinusoid> waves(static_cast<size_t>(3 * o.components));
  for (int j = 0; j < motion.joints; ++j) {
    // Drawn for every joint, moving or not, so that one joint's status does
    // not change the offsets of the others.
    for (auto& w : waves) {
      const double period = o.min_period_s + (o.max_period_s - o.min_period_s) * uniform01(rng);
      w.omega = 2 * std::numbers::pi / period;
      w.phase = 2 * std::numbers::pi * uniform01(rng);
    }
    if ((j == 0 && !o.jitter_root) || !is_moving(motion, j, threshold)) continue;
    for (int f = 0; f < motion.frames; ++f) {
      const double t = f / motion.fps;
      Vec3 v = Vec3::Zero();
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < o.components; ++c) {
          const Sinusoid& w = waves[static_cast<size_t>(a * o.components + c)];
          v[a] += std::sin(w.omega * t + w.phase);
        }
      v *= scale;
      const double angle = v.norm();
      const Quat offset = angle > 0 ? Quat(Eigen::AngleAxisd(angle, v / angle)) : Quat::Identity();
      out.rotation(f, j) = (motion.rotation(f, j) * offset).normalized();
    }
  }
  return out;
}

}  // namespace omc
