// The sequence methods whose subject comes from the window's ground truth
// (hybrid, ik-gt) calibrate once per window: the window's other test
// conditions reuse the subject (no setup time, the same result as a fresh
// calibration); another window calibrates again.
#include <gtest/gtest.h>

#include "../train/train_fixtures.hpp"
#include "nfill_fixture.hpp"
#include "openmocap/compare/method_registry.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/compare/test_conditions.hpp"
#include "openmocap/dataset/shard.hpp"

namespace omc {
namespace {

struct Window {
  Shard shard;
  std::string file;
  Json rates;
};

Window test_window() {
  ShardReader r(test::tiny_dataset());
  const int i = r.split("test").at(0);
  Window w{r.load(i), (r.dir() / r.entries()[i].file).string(), condition_rates(r.manifest(), {})};
  return w;
}

/// Solves `frames` frames of the window under `kind` (prepare, then solve).
std::vector<SolverModel::Output> solve(CompareMethod& m, const Window& w, ConditionKind kind, int frames) {
  const ConditionInput ci = make_condition_input(w.shard, w.file, kind, w.rates, {});
  MethodInput in;
  in.shard = &w.shard;
  in.shard_file = w.file;
  in.condition = condition_name(kind);
  in.frames = frames;
  in.markers = w.shard.markers;
  in.positions = ci.positions.data();
  in.visible = ci.visible.data();
  in.fps = w.shard.fps;
  std::vector<SolverModel::Output> out;
  m.prepare(in);
  m.solve(in, out);
  return out;
}

MethodSettings settings() {
  MethodSettings s;
  s.default_model = test::source_dir() / "models" / "default";
  s.calib_frames = 20;
  return s;
}

TEST(CalibrationReuse, HybridCalibratesOncePerWindowNotPerCondition) {
  const Window w = test_window();
  const int F = w.shard.frames;
  auto m = make_method(parse_method_spec("hybrid"), settings());
  solve(*m, w, ConditionKind::RayRandom, F);
  EXPECT_EQ(m->info()["calibrations"], 1);
  EXPECT_GT(m->last_solve_setup_seconds(), 0.0);

  const auto reused = solve(*m, w, ConditionKind::Random, F);
  EXPECT_EQ(m->info()["calibrations"], 1);
  EXPECT_EQ(m->info()["calibration_reuses"], 1);
  EXPECT_EQ(m->last_solve_setup_seconds(), 0.0);  // no calibration ran

  // The reused subject gives what a fresh calibration gives.
  auto fresh_method = make_method(parse_method_spec("hybrid"), settings());
  const auto fresh = solve(*fresh_method, w, ConditionKind::Random, F);
  EXPECT_EQ(fresh_method->info()["calibrations"], 1);
  ASSERT_EQ(reused.size(), fresh.size());
  for (size_t f = 0; f < fresh.size(); ++f) {
    ASSERT_EQ(reused[f].joints.size(), fresh[f].joints.size());
    for (size_t j = 0; j < fresh[f].joints.size(); ++j)
      EXPECT_NEAR((reused[f].joints[j] - fresh[f].joints[j]).norm(), 0.0, 1e-9) << f << " " << j;
  }

  // Another window of the same shard is another calibration.
  solve(*m, w, ConditionKind::Ray, F - 5);
  EXPECT_EQ(m->info()["calibrations"], 2);
  EXPECT_GT(m->last_solve_setup_seconds(), 0.0);
}

TEST(CalibrationReuse, IkGroundTruthReusesIkMarkersDoesNot) {
  const Window w = test_window();
  MethodSettings s = settings();
  s.calib_solve_frames = 4;
  s.ik_iterations = 5;
  for (const char* kind : {"ik-gt", "ik-markers"}) {
    auto m = make_method(parse_method_spec(kind), s);
    solve(*m, w, ConditionKind::RayRandom, w.shard.frames);
    solve(*m, w, ConditionKind::Random, w.shard.frames);
    // Markers calibration depends on the condition's input: it runs again.
    EXPECT_EQ(m->info()["calibrations"], std::string(kind) == "ik-gt" ? 1 : 2) << kind;
  }
}

/// The window's input under `kind` as a real take gives it: no shard.
MethodInput shardless_input(const Window& w, const ConditionInput& ci) {
  MethodInput in;
  in.shard_file = "take.c3d";
  in.condition = "take";
  in.frames = w.shard.frames;
  in.markers = w.shard.markers;
  in.positions = ci.positions.data();
  in.visible = ci.visible.data();
  in.fps = w.shard.fps;
  return in;
}

// A real take has no shard (compare --real-take): ik-markers calibrates from
// the markers it is given and solves.
TEST(CalibrationReuse, IkMarkersSolvesWithoutAShard) {
  const Window w = test_window();
  MethodSettings s = settings();
  s.calib_solve_frames = 4;
  s.ik_iterations = 5;
  auto m = make_method(parse_method_spec("ik-markers"), s);
  const ConditionInput ci = make_condition_input(w.shard, w.file, ConditionKind::RayRandom, w.rates, {});
  const MethodInput in = shardless_input(w, ci);
  std::vector<SolverModel::Output> out;
  m->prepare(in);
  m->solve(in, out);
  ASSERT_EQ(static_cast<int>(out.size()), w.shard.frames);
  int valid = 0;
  for (const auto& o : out) valid += o.valid ? 1 : 0;
  EXPECT_GT(valid, w.shard.frames / 2);
  EXPECT_EQ(m->info()["calibrations"], 1);
  // ik-gt needs the ground truth a take does not have: a clear error.
  auto gt = make_method(parse_method_spec("ik-gt"), s);
  EXPECT_THROW(gt->prepare(in), Error);
}

// The registry's neighbour-fill serves both: with a shard its card's subject
// (ground truth, once per window); without one (a real take) the subject
// calibrated from the markers it is given, in prepare.
TEST(CalibrationReuse, NeighbourFillSolvesWithoutAShard) {
  const Window w = test_window();
  const int F = w.shard.frames;
  MethodSettings s = settings();
  s.calib_solve_frames = 4;
  const MethodSpec spec = parse_method_spec("neighbour-fill=" + test::tiny_neighbour_fill_model().string());
  auto m = make_method(spec, s);
  const ConditionInput ci = make_condition_input(w.shard, w.file, ConditionKind::RayRandom, w.rates, {});
  const MethodInput in = shardless_input(w, ci);
  std::vector<SolverModel::Output> out;
  m->prepare(in);
  m->solve(in, out);
  ASSERT_EQ(static_cast<int>(out.size()), F);
  int valid = 0;
  for (int f = 0; f < F; ++f) {
    int seen = 0;
    for (int k = 0; k < in.markers; ++k) seen += in.visible[static_cast<size_t>(f) * in.markers + k] ? 1 : 0;
    EXPECT_EQ(out[f].num_visible, seen) << f;
    if (!out[f].valid) continue;
    ++valid;
    for (const auto& j : out[f].joints) EXPECT_TRUE(j.allFinite()) << f;
  }
  EXPECT_GT(valid, F / 2);
  const Json info = m->info();
  EXPECT_EQ(info["subject"], "markers (real take)");
  EXPECT_EQ(info["calibrations"], 1);
  EXPECT_EQ(info["calib_frames"], s.calib_frames);
  EXPECT_FALSE(info["fill_rules"].empty());
  // A window it was not prepared for: a clear error, not a stale subject.
  MethodInput other = in;
  other.frames = F - 5;
  EXPECT_THROW(m->solve(other, out), Error);

  // With a shard: the card's ground-truth subject, calibrated once per window.
  auto ms = make_method(spec, s);
  solve(*ms, w, ConditionKind::RayRandom, F);
  solve(*ms, w, ConditionKind::Random, F);
  EXPECT_EQ(ms->info()["calibrations"], 1);
  EXPECT_EQ(ms->info()["calibration_reuses"], 1);
  EXPECT_FALSE(ms->info().contains("subject"));
}

}  // namespace
}  // namespace omc
