// Baselines: one IK frame (warm and cold start), neighbour fill, and the
// hybrid (network + IK) per frame, on the model card's template subject with
// markers made by FK of a known pose (41 markers, 31 joints), single thread.
#include <benchmark/benchmark.h>

#include <random>

#include "openmocap/baselines/hybrid.hpp"
#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/baselines/neighbour_fill.hpp"
#include "openmocap/baselines/subject.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace {

using namespace omc;

const SubjectModel& subject() {
  static const SubjectModel s = subject_from_model_card(default_model_dir());
  return s;
}

IkPose pose(double amplitude, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  IkPose p;
  p.root = Vec3(0.1, 0.2, 1.0);
  for (int j = 0; j < subject().joints(); ++j)
    p.local.push_back(Quat(Eigen::AngleAxisd(amplitude * std::abs(u(rng)), Vec3(u(rng), u(rng), u(rng)).normalized())));
  return p;
}

std::vector<Vec3> markers(const IkPose& p) {
  Pose w;
  forward_kinematics(subject().skeleton, p.local, p.root, w);
  std::vector<Vec3> m;
  subject().markers_of_pose(w, m);
  return m;
}

void BM_IkFrameWarm(benchmark::State& state) {
  const IkSolver ik(subject());
  const IkPose a = pose(0.3, 1);
  IkPose b = a;
  const IkPose d = pose(0.03, 2);
  for (int j = 0; j < subject().joints(); ++j) b.local[j] = a.local[j] * d.local[j];
  const auto m = markers(b);
  const std::vector<std::uint8_t> vis(m.size(), 1);
  for (auto _ : state) benchmark::DoNotOptimize(ik.solve_frame(m, vis, a, a, &a));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_IkFrameWarm)->Unit(benchmark::kMillisecond);

void BM_IkFrameCold(benchmark::State& state) {
  const IkSolver ik(subject());
  const auto m = markers(pose(0.3, 3));
  const std::vector<std::uint8_t> vis(m.size(), 1);
  for (auto _ : state) {
    const IkPose c = ik.cold_start(m, vis);
    benchmark::DoNotOptimize(ik.solve_frame(m, vis, c, c, nullptr));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_IkFrameCold)->Unit(benchmark::kMillisecond);

void BM_NeighbourFill(benchmark::State& state) {
  const int F = 300;
  std::vector<Vec3> pos;
  std::vector<std::uint8_t> vis;
  std::mt19937 rng(4);
  std::bernoulli_distribution hide(0.1);
  for (int f = 0; f < F; ++f) {
    const auto m = markers(pose(0.3 + 0.001 * f, 5));
    for (const auto& x : m) {
      pos.push_back(x);
      vis.push_back(!hide(rng));
    }
  }
  for (auto _ : state) benchmark::DoNotOptimize(neighbour_fill(subject(), F, pos, vis));
  state.SetItemsProcessed(state.iterations() * F);
}
BENCHMARK(BM_NeighbourFill)->Unit(benchmark::kMillisecond);

// 60 frames of a slow motion, 10 % of the markers hidden: network on every
// frame, then the IK warm-started from the network with the thin-segment fill.
void BM_HybridFrame(benchmark::State& state) {
  static const SolverModel model = SolverModel::load(default_model_dir());
  const int F = 60;
  std::vector<Vec3f> pos;
  std::vector<std::uint8_t> vis;
  std::mt19937 rng(6);
  std::bernoulli_distribution hide(0.1);
  for (int f = 0; f < F; ++f)
    for (const auto& x : markers(pose(0.3 + 0.002 * f, 7))) {
      const bool v = !hide(rng);
      vis.push_back(v ? 1 : 0);
      pos.push_back(v ? Vec3f(x.cast<float>()) : Vec3f(NAN, NAN, NAN));
    }
  for (auto _ : state) benchmark::DoNotOptimize(solve_hybrid(subject(), model, F, pos, vis));
  state.SetItemsProcessed(state.iterations() * F);
}
BENCHMARK(BM_HybridFrame)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
