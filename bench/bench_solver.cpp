// Solver speed: the Eigen inference path (position net + Kabsch alignment +
// rotation net) for the default architecture (width 128, depth 4, 4 heads,
// mlp 2, rot_depth 3; K = 41 markers, J = 31 joints), single frame and
// batched, and the libtorch forward of the same nets for comparison.
//   build/bin/bench_solver [--benchmark_filter=Eigen]
// and the shipped model (BM_ShippedModel; --benchmark_filter=Shipped), with
// its single-frame latency distribution (BM_ShippedModelLatency: p50, p99).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <random>

#include "openmocap/solver/random_weights.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/solver/take_solve.hpp"
#ifdef OPENMOCAP_HAVE_TORCH
#include "openmocap/train/cpu_runtime.hpp"
#include "openmocap/train/nets.hpp"
#endif

namespace {

using namespace omc;

SolverConfig bench_config() {
  SolverConfig c;  // defaults: 128 x 4, 4 heads, mlp 2, rot_depth 3, joint tokens
  c.layout = "cmu41";
  for (int k = 0; k < 41; ++k) c.marker_names.push_back("M" + std::to_string(k));
  for (int j = 0; j < 31; ++j) {
    c.joint_names.push_back("J" + std::to_string(j));
    c.parents.push_back(j - 1);
  }
  c.reference_indices = {0, 1, 2, 3, 4, 5};
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.3);
  for (int k = 0; k < 41; ++k) c.rest_markers.emplace_back(n(rng), n(rng), n(rng));
  return c;
}

struct Input {
  std::vector<Vec3f> markers;
  std::vector<std::uint8_t> visible;
};
Input make_input(int frames, int K) {
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0, 0.4f);
  std::bernoulli_distribution occ(0.2);
  Input in;
  for (int i = 0; i < frames * K; ++i) {
    in.markers.emplace_back(g(rng) + 1.0f, g(rng), g(rng) + 1.0f);
    in.visible.push_back(occ(rng) ? 0 : 1);
  }
  return in;
}

const SolverModel& model() {
  static const SolverModel m = [] {
    ModelCard card;
    card.config = bench_config();
    return SolverModel::from_weights(card, random_solver_weights(card.config, 2, 0.1f));
  }();
  return m;
}

void BM_EigenSolveSingleFrame(benchmark::State& state) {
  const auto& m = model();
  auto in = make_input(1, m.num_markers());
  SolverModel::Workspace ws;
  SolverModel::Output out;
  for (auto _ : state) {
    m.solve(in.markers.data(), in.visible.data(), out, ws);
    benchmark::DoNotOptimize(out.joints.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EigenSolveSingleFrame)->Unit(benchmark::kMicrosecond);

void BM_EigenSolveBatch(benchmark::State& state) {
  const auto& m = model();
  const int B = static_cast<int>(state.range(0));
  auto in = make_input(B, m.num_markers());
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> out;
  for (auto _ : state) {
    m.solve_batch(in.markers.data(), in.visible.data(), B, out, ws);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * B);
}
BENCHMARK(BM_EigenSolveBatch)->Arg(8)->Arg(64)->Arg(256)->Unit(benchmark::kMillisecond);

// The shipped model (models/default, the product's architecture), one frame
// and batches of 64 per call, on 1 and 2 threads (each thread its own
// workspace, the same model): issue 4's targets are p99 <= 4 ms a frame on
// one thread and >= 2,000 frames/s batched on 2 cores. items/s is frames/s
// over wall time (UseRealTime), summed over the threads.
const SolverModel* shipped_model() {
  static const std::unique_ptr<SolverModel> m = []() -> std::unique_ptr<SolverModel> {
    const auto dir = default_model_dir();
    if (!std::filesystem::exists(model_card_path(dir))) return nullptr;
    return std::make_unique<SolverModel>(SolverModel::load(dir));
  }();
  return m.get();
}

void run_shipped(benchmark::State& state, const SolveOptions& options) {
  const SolverModel* m = shipped_model();
  if (!m) {
    state.SkipWithError("no shipped model (models/default)");
    return;
  }
  const int B = static_cast<int>(state.range(0));
  auto in = make_input(B, m->num_markers());
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> out;
  SolverModel::Output one;
  for (auto _ : state) {
    if (B == 1)
      m->solve(in.markers.data(), in.visible.data(), one, ws, options);
    else
      m->solve_batch(in.markers.data(), in.visible.data(), B, out, ws, options);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * B);
}
void BM_ShippedModel(benchmark::State& state) { run_shipped(state, {}); }
BENCHMARK(BM_ShippedModel)->Arg(1)->Arg(4)->Arg(16)->Arg(64)->Threads(1)->Threads(2)->UseRealTime()->Unit(benchmark::kMicrosecond);

// Issue 4's latency target is on the tail: each single-frame solve is timed
// on its own (steady_clock) over 512 different frames in turn, and the
// distribution comes out as counters p50_us, p99_us and max_us (the
// benchmark's own Time column is the mean).
void BM_ShippedModelLatency(benchmark::State& state) {
  const SolverModel* m = shipped_model();
  if (!m) {
    state.SkipWithError("no shipped model (models/default)");
    return;
  }
  constexpr int kFrames = 512;
  const size_t K = static_cast<size_t>(m->num_markers());
  auto in = make_input(kFrames, m->num_markers());
  SolverModel::Workspace ws;
  SolverModel::Output one;
  std::vector<double> us;
  us.reserve(1 << 16);
  size_t f = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    m->solve(in.markers.data() + f * K, in.visible.data() + f * K, one, ws);
    benchmark::ClobberMemory();
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    f = (f + 1) % kFrames;
  }
  std::sort(us.begin(), us.end());
  auto at = [&](double q) { return us[std::min(us.size() - 1, static_cast<size_t>(q * us.size()))]; };
  state.counters["p50_us"] = at(0.50);
  state.counters["p99_us"] = at(0.99);
  state.counters["max_us"] = us.back();
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ShippedModelLatency)->Threads(1)->UseRealTime()->Unit(benchmark::kMicrosecond);

// One rotation-net pass a frame (SolveOptions::mirror_rotation off), against
// the card's choice above (the shipped card asks for the mirror pass).
void BM_ShippedModelOneRotationPass(benchmark::State& state) {
  SolveOptions o;
  o.mirror_rotation = MirrorRotation::off;
  run_shipped(state, o);
}
BENCHMARK(BM_ShippedModelOneRotationPass)->Arg(1)->Arg(16)->Arg(64)->Threads(1)->Threads(2)->UseRealTime()->Unit(benchmark::kMicrosecond);

// The same with test-time mirror averaging (SolveOptions::mirror_average:
// two solves a frame).
void BM_ShippedModelMirrorAverage(benchmark::State& state) {
  SolveOptions o;
  o.mirror_average = true;
  run_shipped(state, o);
}
BENCHMARK(BM_ShippedModelMirrorAverage)->Arg(1)->Arg(16)->Threads(1)->Threads(2)->UseRealTime()->Unit(benchmark::kMicrosecond);

#ifdef OPENMOCAP_HAVE_TORCH
// libtorch forward of the same architecture (fresh weights), the whole
// pipeline (centre, position net, Kabsch, rotation net); range(1) = threads.
void BM_TorchSolve(benchmark::State& state) {
  const int B = static_cast<int>(state.range(0));
  train::configure_cpu_runtime({.threads = static_cast<int>(state.range(1)), .tune_heap = false});
  torch::NoGradGuard ng;
  auto nets = train::make_nets(bench_config());
  nets.train(false);
  auto in = make_input(B, 41);
  auto markers = torch::from_blob(in.markers.data(), {B, 41, 3}, torch::kFloat).clone();
  auto visible = torch::from_blob(in.visible.data(), {B, 41}, torch::kUInt8).clone();
  for (auto _ : state) {
    auto o = train::solve(nets, markers, visible);
    benchmark::DoNotOptimize(o.joints.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * B);
}
BENCHMARK(BM_TorchSolve)->Args({1, 1})->Args({256, 1})->Args({256, 2})->Unit(benchmark::kMillisecond);
#endif

}  // namespace

BENCHMARK_MAIN();
