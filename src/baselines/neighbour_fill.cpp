#include "openmocap/baselines/neighbour_fill.hpp"

#include <chrono>
#include <cmath>
#include <map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rigid.hpp"

namespace omc {

const char* fill_rule_name(FillRule r) {
  switch (r) {
    case FillRule::Observed: return "observed";
    case FillRule::Rigid: return "rigid";
    case FillRule::RigidPrevious: return "rigid_previous";
    case FillRule::Interpolated: return "interpolated";
    case FillRule::Held: return "held";
    case FillRule::Unfilled: return "unfilled";
  }
  return "?";
}

Json NeighbourFillResult::counts_json() const {
  Json j = Json::object();
  for (int r = 0; r < 6; ++r) j[fill_rule_name(static_cast<FillRule>(r))] = count[r];
  return j;
}

NeighbourFillResult neighbour_fill(const SubjectModel& subject, int frames, std::span<const Vec3> positions,
                                   std::span<const std::uint8_t> visible, const NeighbourFillOptions& o) {
  subject.validate();
  const int K = subject.markers();
  if (frames < 0 || static_cast<std::int64_t>(positions.size()) != static_cast<std::int64_t>(frames) * K ||
      visible.size() != positions.size())
    throw Error("neighbour fill: " + std::to_string(frames) + " frames of " + std::to_string(K) + " markers need " +
                std::to_string(static_cast<std::int64_t>(frames) * K) + " positions and visibilities, got " +
                std::to_string(positions.size()) + " and " + std::to_string(visible.size()));
  if (o.max_gap_frames < 0) throw Error("neighbour fill: max_gap_frames must be >= 0");
  const auto t0 = std::chrono::steady_clock::now();
  NeighbourFillResult r;
  r.frames = frames;
  r.markers = K;
  const size_t n = positions.size();
  r.positions.assign(n, Vec3::Zero());
  r.filled.assign(n, 0);
  r.rule.assign(n, FillRule::Unfilled);
  std::vector<std::uint8_t> obs(n, 0);
  for (size_t i = 0; i < n; ++i)
    if (visible[i] && positions[i].allFinite()) {
      obs[i] = 1;
      r.positions[i] = positions[i];
      r.filled[i] = 1;
      r.rule[i] = FillRule::Observed;
    }

  // Segments: markers on the same bone, rest configuration = their offsets.
  std::map<int, std::vector<int>> seg;
  for (int k = 0; k < K; ++k) seg[subject.marker_bone[k]].push_back(k);
  if (o.rigid) {
    std::map<int, Mat3> last_R;  // segment orientation of the latest fitted frame
    std::vector<Vec3> from, to;
    for (int f = 0; f < frames; ++f) {
      const size_t base = static_cast<size_t>(f) * K;
      for (const auto& [bone, ks] : seg) {
        if (ks.size() < 2) continue;
        from.clear();
        to.clear();
        int missing = 0;
        for (int k : ks) {
          if (obs[base + k]) {
            from.push_back(subject.marker_offsets[k]);
            to.push_back(positions[base + k]);
          } else {
            ++missing;
          }
        }
        RigidTransform T;
        FillRule rule = FillRule::Unfilled;
        if (from.size() >= 3) {
          const KabschResult kr = kabsch(from, to);
          if (kr.rms > o.max_rigid_rms_m || !kr.transform.R.allFinite()) continue;
          T = kr.transform;
          last_R[bone] = T.R;
          rule = FillRule::Rigid;
        } else if (from.size() == 2 && o.two_marker_previous && last_R.count(bone)) {
          const Mat3& Rp = last_R[bone];
          const Vec3 a = Rp * (from[1] - from[0]), b = to[1] - to[0];
          // Two markers fix the distance between them: one that disagrees
          // with the rest offsets is not this rigid segment.
          if (a.norm() < 1e-6 || std::abs(a.norm() - b.norm()) > o.max_rigid_rms_m) continue;
          const Mat3 swing = Quat::FromTwoVectors(a, b).toRotationMatrix();
          T.R = swing * Rp;
          T.t = 0.5 * (to[0] + to[1]) - T.R * (0.5 * (from[0] + from[1]));
          last_R[bone] = T.R;
          rule = FillRule::RigidPrevious;
        } else {
          continue;
        }
        if (missing == 0) continue;
        for (int k : ks)
          if (!obs[base + k]) {
            r.positions[base + k] = T * subject.marker_offsets[k];
            r.filled[base + k] = 1;
            r.rule[base + k] = rule;
          }
      }
    }
  }

  // Short gaps between observed samples, per marker.
  auto at = [&](int f, int k) -> const Vec3& { return positions[static_cast<size_t>(f) * K + k]; };
  auto is_obs = [&](int f, int k) { return f >= 0 && f < frames && obs[static_cast<size_t>(f) * K + k]; };
  if (o.max_gap_frames > 0)
    for (int k = 0; k < K; ++k) {
      int f = 0;
      while (f < frames) {
        if (is_obs(f, k)) {
          ++f;
          continue;
        }
        int e = f;
        while (e < frames && !is_obs(e, k)) ++e;  // gap [f, e)
        const int a = f - 1, b = e;
        bool any_unfilled = false;
        for (int g = f; g < e; ++g) any_unfilled |= !r.filled[static_cast<size_t>(g) * K + k];
        if (a >= 0 && b < frames && any_unfilled) {
          // A run of unfilled frames inside the observed gap, at most max_gap_frames long.
          int g = f;
          while (g < e) {
            if (r.filled[static_cast<size_t>(g) * K + k]) {
              ++g;
              continue;
            }
            int h = g;
            while (h < e && !r.filled[static_cast<size_t>(h) * K + k]) ++h;
            if (h - g <= o.max_gap_frames) {
              // Ends: the nearest filled (observed or rigid) samples around the run.
              const int pa = g - 1, pb = h;
              const Vec3 Pa = r.positions[static_cast<size_t>(pa) * K + k], Pb = r.positions[static_cast<size_t>(pb) * K + k];
              const double span = pb - pa;
              Vec3 Ma = Pb - Pa, Mb = Pb - Pa;  // tangents per span (linear motion: exact)
              if (o.interpolation == NeighbourFillOptions::Interpolation::CubicHermite) {
                if (is_obs(pa - 1, k)) Ma = (Pa - at(pa - 1, k)) * span;
                if (is_obs(pb + 1, k)) Mb = (at(pb + 1, k) - Pb) * span;
              }
              for (int x = g; x < h; ++x) {
                const double u = (x - pa) / span;
                Vec3 p;
                if (o.interpolation == NeighbourFillOptions::Interpolation::Linear) {
                  p = (1 - u) * Pa + u * Pb;
                } else {
                  const double u2 = u * u, u3 = u2 * u;
                  p = (2 * u3 - 3 * u2 + 1) * Pa + (u3 - 2 * u2 + u) * Ma + (-2 * u3 + 3 * u2) * Pb + (u3 - u2) * Mb;
                }
                const size_t i = static_cast<size_t>(x) * K + k;
                r.positions[i] = p;
                r.filled[i] = 1;
                r.rule[i] = FillRule::Interpolated;
              }
            }
            g = h;
          }
        }
        f = e;
      }
    }

  if (o.hold)
    for (int k = 0; k < K; ++k) {
      int last = -1;
      std::vector<int> next(frames, -1);
      for (int f = frames - 1, nx = -1; f >= 0; --f) {
        if (r.filled[static_cast<size_t>(f) * K + k] && r.rule[static_cast<size_t>(f) * K + k] != FillRule::Held) nx = f;
        next[f] = nx;
      }
      for (int f = 0; f < frames; ++f) {
        const size_t i = static_cast<size_t>(f) * K + k;
        if (r.filled[i]) {
          if (r.rule[i] != FillRule::Held) last = f;
          continue;
        }
        const int nx = next[f];
        int src = -1;
        if (last >= 0 && nx >= 0) src = (f - last <= nx - f) ? last : nx;
        else src = last >= 0 ? last : nx;
        if (src < 0) continue;
        r.positions[i] = r.positions[static_cast<size_t>(src) * K + k];
        r.filled[i] = 1;
        r.rule[i] = FillRule::Held;
      }
    }
  for (size_t i = 0; i < n; ++i) ++r.count[static_cast<int>(r.rule[i])];
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace omc
