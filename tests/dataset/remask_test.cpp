// Remasked datasets: random-only repeats the synth's random-only draw and
// has no ray occlusion; real gaps follow the take's mask in time (cyclic,
// one start per shard); the derived folder holds only the chosen splits;
// bad input is refused with the file named.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <filesystem>

#include <fmt/format.h>

#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/dataset/manifest.hpp"
#include "openmocap/dataset/remask.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "test_data.hpp"

namespace {

using namespace omc;
namespace fs = std::filesystem;

Shard clean_shard(int F, int K, std::uint64_t seed = 1) {
  Shard s;
  s.allocate(F, K, 1);
  std::mt19937_64 rng(seed);
  for (auto& x : s.M) x = static_cast<float>(uniform01(rng) * 2 - 1);
  s.M1 = s.M;
  std::fill(s.visible.begin(), s.visible.end(), 1);
  s.parents = {-1};
  s.joint_names = {"Hips"};
  s.marker_names.resize(K);
  for (int k = 0; k < K; ++k) s.marker_names[k] = "M" + std::to_string(k);
  s.fps = 120.f;
  return s;
}

fs::path write_dataset(const std::string& name, const std::vector<std::pair<std::string, Shard>>& shards) {
  const fs::path dir = test::temp_dir(name);
  Json list = Json::array();
  int i = 0;
  for (const auto& [split, s] : shards) {
    const std::string file = fmt::format("s{}.npz", i);
    write_shard(dir / file, s);
    list.push_back({{"index", i++}, {"file", file}, {"split", split}, {"motion", "m"}, {"body", "b"}});
  }
  save_json(dir / "manifest.json", {{"format", "openmocap-dataset"},
                                    {"version", 1},
                                    {"settings", {{"seed", 7}, {"corruption", {{"occlusion_sigma", 0.2}}}}},
                                    {"shards", list}});
  return dir;
}

TEST(Remask, RandomOnlyIsTheCorruptionOfTheCleanMarkersWithNoRays) {
  const Shard s = clean_shard(400, 20);
  RemaskOptions o;
  o.corruption.occlusion_sigma = 0.2;
  o.corruption.shift_sigma = 0.1;
  o.seed = 5;
  const Shard r = remask_shard(s, o, "a.npz");
  // The same draw synth makes for its random-only statistics.
  CorruptionOptions co = o.corruption;
  co.seed = stable_hash("a.npz", 5);
  std::vector<Eigen::Vector3f> clean(s.visible.size());
  for (size_t i = 0; i < clean.size(); ++i) clean[i] = {s.M[i * 3], s.M[i * 3 + 1], s.M[i * 3 + 2]};
  const CorruptionResult want = corrupt_markers(s.frames, s.markers, clean.data(), nullptr, co);
  EXPECT_EQ(r.visible, want.visible);
  EXPECT_EQ(r.shifted, want.shifted);
  EXPECT_EQ(std::count(r.ray_occluded.begin(), r.ray_occluded.end(), 1), 0);
  EXPECT_NEAR(r.occluded_fraction(), expected_clipped_half_normal_mean(0.2), 0.03);
  for (size_t i = 0; i < r.visible.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      if (!r.visible[i]) {
        ASSERT_EQ(r.M1[i * 3 + a], 0.f);
      } else if (!r.shifted[i]) {
        ASSERT_EQ(r.M1[i * 3 + a], s.M[i * 3 + a]);
      }
    }
  EXPECT_EQ(r.M, s.M);
  EXPECT_EQ(r.J_t, s.J_t);
  // Another name, another draw; the same name, the same draw.
  EXPECT_NE(remask_shard(s, o, "b.npz").visible, r.visible);
  EXPECT_EQ(remask_shard(s, o, "a.npz").visible, r.visible);
}

TEST(Remask, RealGapsFollowTheTakeInTime) {
  const int K = 4, T = 16;
  RealGapMask g;
  g.source = "take.c3d";
  g.fps = 120;
  g.frames = T;
  for (int k = 0; k < K; ++k) g.markers.push_back("M" + std::to_string(k));
  for (int f = 0; f < T; ++f)
    for (int k = 0; k < K; ++k) g.visible.push_back(((f >> k) & 1) ? 0 : 1);  // 16 distinct rows
  Shard s = clean_shard(50, K);
  s.fps = 60.f;  // half the take's rate: every other take frame
  RemaskOptions o;
  o.mode = RemaskOptions::Mode::RealGaps;
  o.corruption.occlusion_sigma = 0;
  o.corruption.shift_sigma = 0;
  o.gaps = {&g};
  const Shard r = remask_shard(s, o, "x.npz");
  auto row = [&](const std::vector<std::uint8_t>& v, int f) {
    return std::vector<std::uint8_t>(v.begin() + f * K, v.begin() + (f + 1) * K);
  };
  int start = -1;
  for (int t = 0; t < T; ++t)
    if (row(g.visible, t) == row(r.visible, 0)) start = t;
  ASSERT_GE(start, 0);
  for (int f = 0; f < s.frames; ++f) {
    ASSERT_EQ(row(r.visible, f), row(g.visible, (start + 2 * f) % T)) << "frame " << f;
    for (int k = 0; k < K; ++k) ASSERT_EQ(r.ray_occluded[f * K + k], r.visible[f * K + k] ? 0 : 1);
  }
  // Another shard starts elsewhere (16 possible starts; these two differ).
  EXPECT_NE(remask_shard(s, o, "y.npz").visible, r.visible);
  // Several takes: each shard uses one of them.
  RealGapMask none = g, all = g;
  std::fill(none.visible.begin(), none.visible.end(), 1);
  std::fill(all.visible.begin(), all.visible.end(), 0);
  o.gaps = {&none, &all};
  int hidden_shards = 0, seen_shards = 0;
  for (int i = 0; i < 20; ++i) {
    const double occ = remask_shard(s, o, fmt::format("{}.npz", i)).occluded_fraction();
    ASSERT_TRUE(occ == 0.0 || occ == 1.0) << occ;
    (occ == 1.0 ? hidden_shards : seen_shards)++;
  }
  EXPECT_GT(hidden_shards, 0);
  EXPECT_GT(seen_shards, 0);
  o.gaps = {&g};
  // A shard of other markers is refused, naming it.
  Shard other = s;
  other.marker_names[2] = "Z";
  try {
    remask_shard(other, o, "other.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("other.npz"), std::string::npos) << e.what();
  }
}

TEST(Remask, DatasetKeepsOnlyTheChosenSplitsAndRecordsTheDerivation) {
  const fs::path in = write_dataset("remask_in", {{"train", clean_shard(30, 5, 1)},
                                                  {"test", clean_shard(30, 5, 2)},
                                                  {"val", clean_shard(30, 5, 3)}});
  const fs::path out = test::temp_dir("remask_out");
  RemaskOptions o;
  o.corruption = corruption_from_manifest(load_json(in / "manifest.json"));
  EXPECT_EQ(o.corruption.occlusion_sigma, 0.2);
  EXPECT_EQ(o.corruption.shift_sigma, CorruptionOptions{}.shift_sigma);  // absent key: default
  o.splits = {"test"};
  o.progress = false;
  const Json summary = remask_dataset(in, out, o);
  EXPECT_EQ(summary["shards"], 1);
  EXPECT_EQ(summary["occluded_fraction_before"], 0.0);
  EXPECT_GT(summary["occluded_fraction_after"].get<double>(), 0.0);
  const ShardReader reader(out);
  ASSERT_EQ(reader.size(), 1);
  EXPECT_EQ(reader.entries()[0].split, "test");
  EXPECT_EQ(reader.manifest()["settings"]["remask"]["mode"], "random-only");
  EXPECT_EQ(reader.manifest()["settings"]["corruption"]["occlusion_sigma"], 0.2);
  const Shard r = reader.load(0);
  EXPECT_EQ(r.visible, remask_shard(clean_shard(30, 5, 2), o, "s1.npz").visible);
  EXPECT_THROW(remask_dataset(in, in, o), Error);
  o.splits = {"tset"};
  EXPECT_THROW(remask_dataset(in, out, o), Error);
}

TEST(Remask, RealGapMaskOf01_01) {
  OMC_REQUIRE_DATA();
  const auto take = test::data_path("markers/real/cmu/01_01.c3d");
  const auto names = MarkerLayout::builtin("cmu41").names();
  const RealGapMask g = read_real_gap_mask(take, names);
  EXPECT_EQ(g.frames, 2751);
  EXPECT_EQ(g.fps, 120);
  EXPECT_TRUE(g.missing.empty());
  ASSERT_EQ(g.visible.size(), size_t(2751) * names.size());
  // The mask is the take's own gaps, marker by marker.
  const MarkerSequence seq = read_c3d_markers(take);
  const int lfhd = static_cast<int>(std::find(seq.labels.begin(), seq.labels.end(), "LFHD") - seq.labels.begin());
  ASSERT_LT(lfhd, seq.marker_count());
  const int k = static_cast<int>(std::find(names.begin(), names.end(), "LFHD") - names.begin());
  for (int f = 0; f < g.frames; ++f) {
    const size_t at = f * seq.labels.size() + lfhd;
    ASSERT_EQ(g.visible[f * names.size() + k], seq.visible[at] && seq.residual[at] != 0);
  }
  EXPECT_GT(g.occluded_fraction(), 0.0);
  // Gap-filled samples (residual 0) are gaps unless asked otherwise.
  const RealGapMask seen = read_real_gap_mask(take, names, false);
  std::int64_t filled = 0;
  for (int f = 0; f < seq.frames; ++f)
    for (size_t kk = 0; kk < names.size(); ++kk) {
      const size_t i = std::find(seq.labels.begin(), seq.labels.end(), names[kk]) - seq.labels.begin();
      if (i < seq.labels.size() && seq.visible[f * seq.labels.size() + i] && seq.residual[f * seq.labels.size() + i] == 0)
        ++filled;
    }
  EXPECT_GT(filled, 0);
  EXPECT_EQ(std::count(seen.visible.begin(), seen.visible.end(), 1) - std::count(g.visible.begin(), g.visible.end(), 1),
            filled);
  EXPECT_THROW(read_real_gap_mask(test::data_path("markers/real/cmu/01_01.c3d"), {"A", "B", "C"}), Error);
  EXPECT_THROW(read_real_gap_mask("missing.c3d", names), Error);
  EXPECT_THROW(read_real_gap_mask("take.bvh", names), Error);
}

TEST(RemaskCli, WritesTheDatasetAndRefusesBadInputInOneLine) {
  const fs::path in = write_dataset("remask_cli_in", {{"train", clean_shard(20, 4, 1)}, {"test", clean_shard(20, 4, 2)}});
  const fs::path out = test::temp_dir("remask_cli_out");
  const std::string cli = "'" + test::cli_path().string() + "' remask --no-progress --data '" + in.string() + "' ";
  const auto ok = test::run_command(cli + "--out '" + out.string() + "' --splits test --json -");
  ASSERT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_NE(ok.output.find("\"occluded_fraction_after\""), std::string::npos) << ok.output;
  EXPECT_EQ(ShardReader(out).size(), 1);
  EXPECT_EQ(ShardReader(out).manifest()["settings"]["remask"]["seed"], 7);  // the source's settings.seed
  struct Bad {
    std::string args, says;
  };
  for (const Bad& b : {Bad{"--out '" + out.string() + "' --mode real-gaps", "--gaps"},
                       Bad{"--out '" + out.string() + "' --gaps x.c3d", "--gaps goes with"},
                       Bad{"--out '" + in.string() + "'", "input dataset"},
                       Bad{"--out '" + out.string() + "' --mode real-gaps --gaps '" + (in / "missing.c3d").string() + "'",
                           "missing.c3d"}}) {
    const auto r = test::run_command(cli + b.args);
    EXPECT_EQ(r.exit_code, 1) << b.args << "\n" << r.output;
    EXPECT_NE(r.output.find(b.says), std::string::npos) << b.args << "\n" << r.output;
  }
}

}  // namespace
