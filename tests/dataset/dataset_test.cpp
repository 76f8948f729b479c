// Dataset module: shard npz round trip (keys, dtypes, shapes), manifest
// splits without leakage, body shape ranges, occlusion-weighted sampler,
// and the generator on a tiny procedural run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include "openmocap/core/error.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/dataset/manifest.hpp"
#include "openmocap/dataset/rig_search.hpp"
#include "openmocap/dataset/sampler.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/dataset/synth.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

Shard tiny_shard(int F = 4, int K = 3, int J = 2) {
  Shard s;
  s.allocate(F, K, J);
  for (size_t i = 0; i < s.M.size(); ++i) s.M[i] = float(i) * 0.5f, s.M1[i] = float(i);
  for (size_t i = 0; i < s.J_t.size(); ++i) s.J_t[i] = float(i) + 0.25f;
  for (size_t i = 0; i < s.J_R.size(); ++i) s.J_R[i] = float(i % 9 == 0 || i % 9 == 4 || i % 9 == 8);
  for (size_t i = 0; i < s.visible.size(); ++i) {
    s.visible[i] = i % 3 != 0;
    s.ray_occluded[i] = i % 5 == 0;
    s.shifted[i] = i % 7 == 0;
    s.cameras[i] = std::uint8_t(i % 13);
  }
  for (size_t i = 0; i < s.J_local.size(); ++i) s.J_local[i] = i % 4 == 0 ? 1.f : 0.f;
  s.parents = {-1, 0};
  s.joint_names = {"Hips", "LeftHandFinger1"};
  s.marker_names = {"LFHD", "RFHD", "LIHAND"};
  s.fps = 120.f;
  s.body_shape = {0.5f, 0.5f, 0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f};
  s.meta = {{"motion_file", "x.bvh"}, {"seed", 3}};
  return s;
}

TEST(Shard, NpzHasExactlyTheDocumentedKeysDtypesAndShapes) {
  const Shard s = tiny_shard();
  const NpzArchive a = shard_to_npz(s);
  std::set<std::string> keys;
  for (const auto& [k, v] : a) keys.insert(k);
  EXPECT_EQ(keys, std::set<std::string>(shard_keys().begin(), shard_keys().end()));
  using S = std::vector<size_t>;
  struct Want {
    const char* key;
    const char* dtype;
    S shape;
  };
  for (const Want& w : {Want{"M1", "<f4", {4, 3, 3}}, Want{"M", "<f4", {4, 3, 3}}, Want{"J_t", "<f4", {4, 2, 3}},
                        Want{"J_R", "<f4", {4, 2, 3, 3}}, Want{"visible", "|u1", {4, 3}},
                        Want{"ray_occluded", "|u1", {4, 3}}, Want{"shifted", "|u1", {4, 3}},
                        Want{"cameras", "|u1", {4, 3}}, Want{"J_local", "<f4", {4, 2, 4}}, Want{"root_t", "<f4", {4, 3}},
                        Want{"parents", "<i4", {2}}, Want{"rest_joints", "<f4", {2, 3}},
                        Want{"rest_markers", "<f4", {3, 3}}, Want{"joint_names", "<U16", {2}},
                        Want{"marker_names", "<U8", {3}}, Want{"fps", "<f4", {}}, Want{"body_shape", "<f4", {8}}}) {
    SCOPED_TRACE(w.key);
    EXPECT_EQ(a.at(w.key).dtype, w.dtype);
    EXPECT_EQ(a.at(w.key).shape, w.shape);
  }
  EXPECT_EQ(a.at("meta").dtype.substr(0, 2), "<U");
  EXPECT_TRUE(a.at("meta").shape.empty());
}

TEST(Shard, WriteReadRoundTrip) {
  const auto dir = test::temp_dir("shard_rt");
  const Shard s = tiny_shard();
  for (bool compress : {true, false}) {
    write_shard(dir / "a.npz", s, compress);
    const Shard r = read_shard(dir / "a.npz");
    EXPECT_EQ(r.frames, 4);
    EXPECT_EQ(r.markers, 3);
    EXPECT_EQ(r.joints, 2);
    EXPECT_EQ(r.M1, s.M1);
    EXPECT_EQ(r.M, s.M);
    EXPECT_EQ(r.J_t, s.J_t);
    EXPECT_EQ(r.J_R, s.J_R);
    EXPECT_EQ(r.visible, s.visible);
    EXPECT_EQ(r.ray_occluded, s.ray_occluded);
    EXPECT_EQ(r.shifted, s.shifted);
    EXPECT_EQ(r.cameras, s.cameras);
    EXPECT_EQ(r.J_local, s.J_local);
    EXPECT_EQ(r.parents, s.parents);
    EXPECT_EQ(r.joint_names, s.joint_names);
    EXPECT_EQ(r.marker_names, s.marker_names);
    EXPECT_EQ(r.fps, 120.f);
    EXPECT_EQ(r.body_shape, s.body_shape);
    EXPECT_EQ(r.meta, s.meta);
  }
  EXPECT_NEAR(s.occluded_fraction(), 4.0 / 12.0, 1e-12);
  auto per = s.frame_occluded_fraction();
  ASSERT_EQ(per.size(), 4u);
  EXPECT_NEAR(per[0], 1.0 / 3, 1e-12);
}

TEST(Shard, MissingOrMalformedKeysNameTheKey) {
  NpzArchive a = shard_to_npz(tiny_shard());
  a.erase("cameras");
  try {
    shard_from_npz(a, "x.npz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cameras"), std::string::npos) << e.what();
  }
  a = shard_to_npz(tiny_shard());
  std::vector<float> bad(5, 0.f);
  a["root_t"] = NpyArray::from_floats({5}, bad.data());
  EXPECT_THROW(shard_from_npz(a, "x.npz"), Error);
  Shard s = tiny_shard();
  s.visible.pop_back();
  EXPECT_THROW(shard_to_npz(s), Error);
}

TEST(Manifest, NameHashKeepsTheSeedsOfExistingDatasets) {
  // Not the published FNV-1a vectors (0xcbf29ce484222325 for ""): the
  // offset basis lacks a digit (see fnv1a64). Pinned, because the shard
  // seeds of every dataset and compare's condition seeds rest on it.
  EXPECT_EQ(fnv1a64(""), 1469598103934665603ull);
  EXPECT_EQ(fnv1a64("a"), 4953267810257967366ull);
  EXPECT_EQ(fnv1a64("foobar"), 9870438755804841970ull);
  EXPECT_NE(stable_hash("a", 1), stable_hash("a", 2));
}

TEST(Manifest, TakeSplitsAreDeterministicDisjointAndSized) {
  std::vector<std::string> takes;
  for (int i = 0; i < 40; ++i) takes.push_back("t" + std::to_string(i));
  takes.push_back("t3");  // a duplicate (same take in BVH and AMC) gets the same split
  const auto a = split_takes(takes, {}), b = split_takes(takes, {});
  EXPECT_EQ(a, b);
  EXPECT_EQ(a[3], a.back());
  int n_test = 0, n_val = 0;
  for (size_t i = 0; i + 1 < takes.size(); ++i) n_test += a[i] == "test", n_val += a[i] == "val";
  EXPECT_EQ(n_test, 4);
  EXPECT_EQ(n_val, 4);
  // Three takes: one of each split.
  auto three = split_takes({"a", "b", "c"}, {});
  EXPECT_EQ(std::set<std::string>(three.begin(), three.end()), (std::set<std::string>{"train", "val", "test"}));
  EXPECT_THROW(split_takes(takes, SplitOptions{0.6, 0.5, 0}), Error);
}

TEST(Manifest, PlanPairsMotionsOnlyWithBodiesOfTheirSplit) {
  std::vector<fs::path> files;
  for (int i = 0; i < 12; ++i) files.push_back(fs::path("asf") / ("0" + std::to_string(i) + "_01.amc"));
  files.push_back("bvh/03_01.amc");  // same take as asf/03_01 (by stem)
  const DatasetPlan p = plan_dataset(files, 3, 7, "cmu41", "ring12", 4);
  EXPECT_EQ(p.bodies.size(), 9u);
  EXPECT_EQ(p.shards.size(), files.size() * 3);
  std::map<std::string, std::set<std::string>> take_split, body_split;
  std::set<std::string> names;
  for (const auto& s : p.shards) {
    const auto& m = p.motions[s.motion];
    const auto& b = p.bodies[s.body];
    EXPECT_EQ(m.split, s.split);
    EXPECT_EQ(b.split, s.split);
    EXPECT_EQ(s.process, s.index % 4);
    take_split[m.take].insert(s.split);
    body_split[b.id].insert(s.split);
    names.insert(s.file);
  }
  EXPECT_EQ(names.size(), p.shards.size());  // unique files
  for (const auto& [t, s] : take_split) EXPECT_EQ(s.size(), 1u) << t;
  for (const auto& [b, s] : body_split) EXPECT_EQ(s.size(), 1u) << b;
  // The manifest is the same whatever process writes it.
  EXPECT_EQ(manifest_json(p, {{"x", 1}}).dump(), manifest_json(plan_dataset(files, 3, 7, "cmu41", "ring12", 4), {{"x", 1}}).dump());
}

TEST(Manifest, BodyShapesInDocumentedRanges) {
  for (int i = 0; i < 200; ++i) {
    const BodyShape s = random_body_shape(11, kSplitNames[i % 3], i);
    EXPECT_NO_THROW(s.validate());
    EXPECT_GE(s.age, 0.375);
    EXPECT_LE(s.age, 0.75);
    EXPECT_GE(s.height, 0.1);
    EXPECT_LE(s.height, 0.9);
    EXPECT_GE(s.proportions, 0.3);
    EXPECT_NEAR(s.african + s.asian + s.caucasian, 1.0, 1e-12);
  }
  EXPECT_EQ(random_body_shape(1, "train", 0).vector(), random_body_shape(1, "train", 0).vector());
  EXPECT_NE(random_body_shape(1, "train", 0).vector(), random_body_shape(1, "test", 0).vector());
}

TEST(Sampler, WeightsFollowTheDocumentedFormula) {
  OcclusionSampler s({9.0, 1.0});
  s.add(std::vector<double>{0.0, 1.0, 0.2});
  s.add(std::vector<double>{0.0});
  const double total = 1 + 10 + 2.8 + 1;
  EXPECT_NEAR(s.probability(0), 1 / total, 1e-12);
  EXPECT_NEAR(s.probability(1), 10 / total, 1e-12);
  EXPECT_NEAR(s.probability(2), 2.8 / total, 1e-12);
  EXPECT_EQ(s.frame(3).shard, 1);
  const auto a = s.sample(20000, 5), b = s.sample(20000, 5);
  int heavy = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].shard, b[i].shard);
    EXPECT_EQ(a[i].frame, b[i].frame);
    heavy += a[i].shard == 0 && a[i].frame == 1;
  }
  EXPECT_NEAR(heavy / 20000.0, 10 / total, 0.02);
  EXPECT_THROW(OcclusionSampler({-1, 1}), Error);
  OcclusionSampler empty;
  std::mt19937_64 rng(1);
  EXPECT_THROW(empty.sample(rng), Error);
}

TEST(Sampler, ShardScaleMultipliesItsFramesWeights) {
  OcclusionSampler s({9.0, 1.0});
  s.add(std::vector<double>{0.0, 1.0}, 3.0);
  s.add(std::vector<double>{0.0});
  const double total = 3 * (1 + 10) + 1;
  EXPECT_NEAR(s.probability(0), 3 / total, 1e-12);
  EXPECT_NEAR(s.probability(1), 30 / total, 1e-12);
  EXPECT_NEAR(s.probability(2), 1 / total, 1e-12);
  int first = 0;
  for (const FrameRef& r : s.sample(20000, 7)) first += r.shard == 0;
  EXPECT_NEAR(first / 20000.0, 33 / total, 0.02);
  for (double bad : {0.0, -1.0, std::nan(""), HUGE_VAL}) EXPECT_THROW(s.add(std::vector<double>{0.5}, bad), Error);
  EXPECT_EQ(s.frames(), 3);  // a refused shard adds nothing
}

TEST(Synth, TinyProceduralRunWritesReadableShards) {
  OMC_REQUIRE_DATA();
  const auto dir = test::temp_dir("synth_lib");
  SynthOptions o;
  o.motions = {test::data_path("motions/cmu/131_03.bvh")};
  o.out = dir;
  o.body = BodyKind::Procedural;
  o.max_frames = 20;
  o.progress = false;
  o.raycaster = RaycasterKind::BruteForce;
  const SynthSummary s = run_synth(o);
  EXPECT_EQ(s.shards, 1);
  EXPECT_EQ(s.frames, 20);
  ShardReader reader(dir);
  ASSERT_EQ(reader.size(), 1);
  const Shard sh = reader.load(0);
  EXPECT_EQ(sh.frames, 20);
  EXPECT_EQ(sh.markers, 41);
  EXPECT_EQ(sh.joints, 31);
  EXPECT_EQ(sh.parents[0], -1);
  // Observed markers in M1 equal M up to the shift; hidden ones are zero.
  for (size_t i = 0; i < sh.visible.size(); ++i) {
    const float* m1 = &sh.M1[i * 3];
    if (!sh.visible[i]) {
      EXPECT_EQ(m1[0], 0.f);
      EXPECT_EQ(m1[2], 0.f);
    } else if (!sh.shifted[i]) {
      EXPECT_EQ(m1[2], sh.M[i * 3 + 2]);
    }
    if (sh.ray_occluded[i]) { EXPECT_EQ(sh.visible[i], 0); }
    if (!sh.ray_occluded[i]) { EXPECT_GE(sh.cameras[i], 2); }
  }
  // Root translation is joint 0's world position; J_R is a rotation.
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(sh.root_t[a], sh.J_t[a], 1e-5);
  Eigen::Map<const Eigen::Matrix<float, 3, 3, Eigen::RowMajor>> R(&sh.J_R[9 * 5]);
  EXPECT_NEAR((R * R.transpose() - Eigen::Matrix3f::Identity()).norm(), 0.f, 1e-5f);
  EXPECT_EQ(sh.meta["take"], "131_03");
}

TEST(Synth, PoseJitterChangesTrainShardsOnly) {
  OMC_REQUIRE_DATA();
  // Two takes: with a test fraction, one is test and one is train.
  auto run = [](double pose_jitter_deg, const std::string& name) {
    SynthOptions o;
    o.motions = {test::data_path("motions/cmu/131_03.bvh"), test::data_path("motions/cmu/02_01.bvh")};
    o.out = test::temp_dir(name);
    o.body = BodyKind::Procedural;
    o.max_frames = 12;
    o.progress = false;
    o.raycaster = RaycasterKind::BruteForce;
    o.seed = 3;
    o.pose_jitter.amplitude_deg = pose_jitter_deg;
    run_synth(o);
    return ShardReader(o.out);
  };
  const ShardReader plain = run(0, "synth_pose_plain"), jittered = run(15, "synth_pose_jitter");
  ASSERT_EQ(plain.size(), 2);
  ASSERT_EQ(jittered.size(), 2);
  ASSERT_EQ(jittered.split("train").size(), 1u);
  ASSERT_EQ(jittered.split("test").size(), 1u);
  EXPECT_EQ(jittered.manifest()["settings"]["pose_jitter"]["amplitude_deg"], 15.0);
  for (const std::string split : {"train", "test"}) {
    const Shard a = plain.load(plain.split(split).at(0)), b = jittered.load(jittered.split(split).at(0));
    ASSERT_EQ(a.J_local.size(), b.J_local.size());
    ASSERT_EQ(a.M.size(), b.M.size());
    double rot = 0, marker = 0;
    for (size_t i = 0; i < a.J_local.size(); ++i) rot = std::max(rot, double(std::abs(a.J_local[i] - b.J_local[i])));
    for (size_t i = 0; i < a.M.size(); ++i) marker = std::max(marker, double(std::abs(a.M[i] - b.M[i])));
    if (split == "train") {
      EXPECT_GT(rot, 0.01) << "train shard not jittered";
      EXPECT_GT(marker, 0.005) << "markers do not follow the jittered pose";
      EXPECT_EQ(b.meta["pose_jitter_deg"], 15.0);
    } else {
      EXPECT_EQ(rot, 0.0) << "test shard changed";
      EXPECT_EQ(marker, 0.0);
      EXPECT_EQ(b.meta["pose_jitter_deg"], 0.0);
    }
    // Joints that never move in the take stay as they are (the CMU hip joints).
    const int J = a.joints;
    for (int j = 1; j < J; ++j) {
      bool moves = false;
      for (int f = 1; f < a.frames && !moves; ++f)
        for (int c = 0; c < 4; ++c)
          moves |= std::abs(a.J_local[(size_t(f) * J + j) * 4 + c] - a.J_local[size_t(j) * 4 + c]) > 1e-6f;
      if (moves) continue;
      for (int f = 0; f < a.frames; ++f)
        for (int c = 0; c < 4; ++c)
          EXPECT_EQ(a.J_local[(size_t(f) * J + j) * 4 + c], b.J_local[(size_t(f) * J + j) * 4 + c]) << a.joint_names[j];
    }
  }
}

TEST(Synth, NanInMotionNamesTheFrame) {
  const auto dir = test::temp_dir("synth_nan");
  const auto bvh = dir / "bad.bvh";
  {
    std::ofstream f(bvh);
    f << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
         " End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 3\nFrame Time: 0.0083333\n"
         "0 90 0 0 0 0\n0 90 0 0 0 0\n0 nan 0 0 0 0\n";
  }
  try {
    read_capture_motion(bvh, 0);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 2"), std::string::npos) << e.what();
  }
}

TEST(RigSearch, RanksCandidatesByKl) {
  OMC_REQUIRE_DATA();
  auto model = make_body(BodyKind::Procedural);
  auto body = model->build();
  const auto layout = MarkerLayout::builtin("cmu41");
  const auto markers = attach_markers(*body, layout);
  const Motion m = retarget_onto_body(read_capture_motion(test::data_path("motions/cmu/131_03.bvh"), 30), *body);
  // Reference: a made-up statistic with some occlusion on the feet.
  std::vector<std::uint8_t> vis(30 * 41, 1);
  for (int f = 5; f < 20; ++f) vis[f * 41 + 33] = 0;
  const OcclusionStats ref = compute_stats(layout.names(), 30, vis.data());
  RigSearchOptions o;
  o.candidates = 4;
  o.raycaster = RaycasterKind::BruteForce;
  const auto ranked = score_random_rigs(*body, markers, {m}, ref, o);
  ASSERT_EQ(ranked.size(), 4u);
  for (size_t i = 1; i < ranked.size(); ++i) EXPECT_LE(ranked[i - 1].kl.combined, ranked[i].kl.combined);
  std::set<int> idx;
  for (const auto& c : ranked) idx.insert(c.index);
  EXPECT_EQ(idx.size(), 4u);
}

}  // namespace
}  // namespace omc
