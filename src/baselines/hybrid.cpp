#include "openmocap/baselines/hybrid.hpp"

#include <chrono>
#include <cmath>

#include "openmocap/core/error.hpp"

namespace omc {

Json HybridCounters::to_json() const {
  return Json{{"frames", frames},
              {"network_invalid_frames", network_invalid_frames},
              {"repeated_frames", repeated_frames},
              {"flagged_frames", flagged_frames},
              {"filled_markers", filled_markers},
              {"segments_completed_by_fill", segments_completed_by_fill},
              {"held_segments", held_segments},
              {"network_seconds", network_seconds},
              {"ik_seconds", ik_seconds}};
}

HybridResult solve_hybrid(const SubjectModel& subject, const SolverModel& model, int frames,
                          std::span<const Vec3f> positions, std::span<const std::uint8_t> visible,
                          const HybridOptions& o) {
  const int J = subject.joints();
  const SolverConfig& c = model.config();
  if (subject.marker_names != c.marker_names)
    throw Error("hybrid: the subject's markers are not the model's (layout " + c.layout + ")");
  std::vector<std::string> joint_names(J);
  for (int j = 0; j < J; ++j) joint_names[j] = subject.skeleton.name(j);
  if (joint_names != c.joint_names) throw Error("hybrid: the subject's joints are not the model's");
  if (positions.size() != visible.size() || static_cast<std::int64_t>(positions.size()) !=
                                                static_cast<std::int64_t>(frames) * subject.markers())
    throw Error("hybrid: " + std::to_string(frames) + " frames of " + std::to_string(subject.markers()) +
                " markers need as many positions and visibilities, got " + std::to_string(positions.size()) +
                " and " + std::to_string(visible.size()));
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<SolverModel::Output> network;
  SolverModel::Workspace ws;
  model.solve_batch(positions.data(), visible.data(), frames, network, ws);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  HybridResult r = solve_hybrid(subject, std::move(network), frames, positions, visible, o);
  r.counters.network_seconds = seconds;
  return r;
}

HybridResult solve_hybrid(const SubjectModel& subject, std::vector<SolverModel::Output> network, int frames,
                          std::span<const Vec3f> positions, std::span<const std::uint8_t> visible,
                          const HybridOptions& o) {
  subject.validate();
  const int K = subject.markers(), J = subject.joints();
  if (static_cast<int>(network.size()) != std::max(frames, 0))
    throw Error("hybrid: " + std::to_string(network.size()) + " network outputs for " + std::to_string(frames) +
                " frames");
  for (const auto& out : network)
    if (out.valid && (static_cast<int>(out.joints.size()) != J || static_cast<int>(out.markers.size()) != K ||
                      static_cast<int>(out.joint_rotations.size()) != J))
      throw Error("hybrid: a network output has " + std::to_string(out.joints.size()) + " joints and " +
                  std::to_string(out.markers.size()) + " markers, the subject " + std::to_string(J) + " and " +
                  std::to_string(K));
  if (frames < 0 || static_cast<std::int64_t>(positions.size()) != static_cast<std::int64_t>(frames) * K ||
      positions.size() != visible.size())
    throw Error("hybrid: " + std::to_string(frames) + " frames of " + std::to_string(K) + " markers need " +
                std::to_string(static_cast<std::int64_t>(frames) * K) + " positions and visibilities, got " +
                std::to_string(positions.size()) + " and " + std::to_string(visible.size()));
  if (!(o.fill_weight >= 0) || !std::isfinite(o.fill_weight)) throw Error("hybrid: fill_weight must be >= 0");

  HybridResult res;
  HybridCounters& n = res.counters;
  n.frames = frames;
  res.network = std::move(network);

  // A joint moves the markers of its subtree: joints_of_marker[k] is the
  // chain root..bone of marker k.
  const int need_min = o.ik.min_segment_markers;
  std::vector<int> subtree(J, 0);
  std::vector<std::vector<int>> joints_of_marker(K);
  for (int k = 0; k < K; ++k)
    for (int j = subject.marker_bone[k]; j >= 0; j = subject.skeleton.parent(j)) {
      ++subtree[j];
      joints_of_marker[k].push_back(j);
    }
  auto need = [&](int j) { return std::min(need_min, subtree[j]); };

  // Network guess, and the IK's input: observed markers + weighted fill.
  IkInitialGuess guess;
  guess.frames = frames;
  guess.local_rotations.resize(static_cast<size_t>(frames) * J, Quat::Identity());
  guess.root_positions.assign(frames, Vec3::Zero());
  guess.valid.assign(frames, 0);
  const size_t n_samples = positions.size();
  std::vector<Vec3> pos(n_samples, Vec3::Zero());
  std::vector<std::uint8_t> vis(n_samples, 0);
  std::vector<double> w(n_samples, 0.0);
  std::vector<int> n_obs(J), n_all(J);
  for (int f = 0; f < frames; ++f) {
    const SolverModel::Output& out = res.network[f];
    if (!out.valid) ++n.network_invalid_frames;
    if (out.valid) {
      // World -> local with the subject's parents (rest orientation identity).
      for (int j = 0; j < J; ++j) {
        const int p = subject.skeleton.parent(j);
        const Quat qw = out.joint_rotations[j].normalized();
        guess.local_rotations[static_cast<size_t>(f) * J + j] =
            p < 0 ? qw : Quat(out.joint_rotations[p].normalized().conjugate() * qw).normalized();
      }
      guess.root_positions[f] = out.joints[0];
      guess.valid[f] = 1;
    }
    std::fill(n_obs.begin(), n_obs.end(), 0);
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(f) * K + k;
      if (!visible[i] || !positions[i].allFinite()) continue;
      pos[i] = positions[i].cast<double>();
      vis[i] = 1;
      w[i] = 1.0;
      for (int j : joints_of_marker[k]) ++n_obs[j];
    }
    n_all = n_obs;
    for (int k = 0; k < K; ++k) {
      const size_t i = static_cast<size_t>(f) * K + k;
      if (vis[i] || !out.valid || !(o.fill_weight > 0) || !out.markers[k].allFinite()) continue;
      const auto& chain = joints_of_marker[k];
      if (o.fill_thin_segments_only &&
          std::none_of(chain.begin(), chain.end(), [&](int j) { return n_obs[j] < need(j); }))
        continue;
      pos[i] = out.markers[k];
      vis[i] = 1;
      w[i] = o.fill_weight;
      ++n.filled_markers;
      for (int j : chain) ++n_all[j];
    }
    for (int j = 0; j < J; ++j)
      if (subtree[j] > 0 && n_obs[j] < need(j) && n_all[j] >= need(j)) ++n.segments_completed_by_fill;
  }

  const IkSolver ik(subject, o.ik);
  res.ik = ik.solve(frames, pos, vis, o.network_init ? &guess : nullptr, w);
  n.ik_seconds = res.ik.seconds;
  n.flagged_frames = res.ik.flagged_frames;
  for (int f = 0; f < frames; ++f) {
    n.held_segments += res.ik.held_joints[f];
    n.repeated_frames += res.ik.solved[f] ? 0 : 1;
  }
  return res;
}

}  // namespace omc
