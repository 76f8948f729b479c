#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/core/rotation.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/solver/alignment.hpp"
#include "openmocap/solver/metrics.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/random_weights.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

// ---- metrics on hand-made cases ----

TEST(Metrics, JpeIsMeanDistanceInCm) {
  std::vector<Vec3> gt = {Vec3(0, 0, 0), Vec3(1, 0, 0)};
  std::vector<Vec3> pred = {Vec3(0.03, 0.04, 0), Vec3(1, 0, 0.01)};  // 5 cm and 1 cm
  EXPECT_NEAR(joint_position_error_cm(pred, gt), 3.0, 1e-9);
}

TEST(Metrics, JoeSkipsLeafJointsAndUsesGeodesicAngle) {
  // chain 0 -> 1 -> 2: joint 2 is a leaf.
  std::vector<int> parents = {-1, 0, 1};
  std::vector<Mat3> gt(3, Mat3::Identity());
  std::vector<Mat3> pred = {axis_rotation(2, deg2rad(10)), axis_rotation(0, deg2rad(30)),
                            axis_rotation(1, deg2rad(90))};
  EXPECT_NEAR(joint_orientation_error_deg(pred, gt, parents), 20.0, 1e-9);
  EXPECT_NEAR(rotation_error_deg(axis_rotation(1, deg2rad(180)), Mat3::Identity()), 180.0, 1e-6);
  auto nl = non_leaf_joints(parents);
  EXPECT_TRUE(nl[0]);
  EXPECT_TRUE(nl[1]);
  EXPECT_FALSE(nl[2]);
}

TEST(Metrics, AccumulatorSplitsMarkersByVisibility) {
  std::vector<int> parents = {-1, 0};
  MetricsAccumulator acc(parents);
  std::vector<Vec3> jg = {Vec3(0, 0, 0), Vec3(0, 0, 1)}, jp = {Vec3(0, 0, 0.02), Vec3(0, 0, 1)};
  std::vector<Mat3> rg(2, Mat3::Identity()), rp = {axis_rotation(0, deg2rad(4)), Mat3::Identity()};
  std::vector<Vec3> mg = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  std::vector<Vec3> mp = {Vec3(0.1, 0, 0), Vec3(0.02, 0, 0), Vec3(0.04, 0, 0)};
  std::vector<std::uint8_t> vis = {0, 1, 1};
  acc.add_frame(jp.data(), jg.data(), rp.data(), rg.data(), mp.data(), mg.data(), vis.data(), 3);
  acc.add_frame(jg.data(), jg.data(), rg.data(), rg.data(), mg.data(), mg.data(), vis.data(), 3);
  auto r = acc.result();
  EXPECT_EQ(r.frames, 2);
  EXPECT_NEAR(r.jpe_cm, 2.0 / 4, 1e-9);       // 2 cm once over 4 joint-frames
  EXPECT_NEAR(r.joe_deg, 4.0 / 2, 1e-9);      // only joint 0 is non-leaf
  EXPECT_NEAR(r.marker_occluded_cm, 10.0 / 2, 1e-9);
  EXPECT_NEAR(r.marker_visible_cm, 6.0 / 4, 1e-9);
  EXPECT_TRUE(r.to_json()["jpe_cm"].is_number());
  MetricsAccumulator empty(parents);
  EXPECT_TRUE(std::isnan(empty.result().jpe_cm));
  EXPECT_TRUE(empty.result().to_json()["jpe_cm"].is_null());
}

// ---- centring and alignment ----

TEST(Alignment, RobustCentreIsPerAxisMedianOfUsableMarkers) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Vec3f> m = {Vec3f(0, 0, 0), Vec3f(1, 10, 5), Vec3f(2, 20, 1), Vec3f(100, 100, 100),
                          Vec3f(nan, 0, 0), Vec3f(3, 30, 2)};
  std::vector<std::uint8_t> v = {1, 1, 1, 0, 1, 1};
  Vec3 c;
  EXPECT_EQ(robust_centre(m.data(), v.data(), 6, c), 4);
  EXPECT_NEAR(c.x(), 1.5, 1e-9);  // median of 0 1 2 3
  EXPECT_NEAR(c.y(), 15, 1e-9);
  EXPECT_NEAR(c.z(), 1.5, 1e-9);  // median of 0 5 1 2
  std::vector<std::uint8_t> none(6, 0);
  EXPECT_EQ(robust_centre(m.data(), none.data(), 6, c), 0);
  EXPECT_TRUE(c.isZero());
}

TEST(Alignment, RecoversRigidTransformFromReferenceMarkers) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.3);
  std::vector<Vec3> target(6), world(10);
  std::vector<int> ref = {2, 3, 5, 7, 8, 9};
  RigidTransform T{axis_angle_to_matrix(Vec3(0.2, -0.4, 1.3)), Vec3(1, 2, 0.5)};
  for (auto& p : world) p = Vec3(n(rng), n(rng), n(rng));
  for (size_t i = 0; i < ref.size(); ++i) target[i] = T * world[ref[i]];
  auto A = align_to_reference(world, ref, target);
  EXPECT_TRUE(A.R.isApprox(T.R, 1e-9));
  EXPECT_TRUE(A.t.isApprox(T.t, 1e-9));
}

// ---- config, card and model files ----

SolverConfig tiny_config(int K = 10, int J = 6) {
  SolverConfig c;
  c.width = 16;
  c.depth = 2;
  c.heads = 2;
  c.mlp_ratio = 2;
  c.rot_depth = 1;
  c.layout = "test";
  // fmt: "M" + std::to_string(k) trips GCC 12's false -Wrestrict (bug 105329)
  // once this helper is inlined with constant sizes.
  for (int k = 0; k < K; ++k) c.marker_names.push_back(fmt::format("M{}", k));
  for (int j = 0; j < J; ++j) {
    c.joint_names.push_back(fmt::format("J{}", j));
    c.parents.push_back(j - 1);
  }
  c.reference_indices = {0, 1, 2, 3};
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 0.3);
  for (int k = 0; k < K; ++k) c.rest_markers.emplace_back(n(rng), n(rng), n(rng));
  return c;
}

TEST(ModelFiles, CardRoundTripsAndModelLoads) {
  ModelCard card;
  card.config = tiny_config();
  card.command = "openmocap train --test";
  card.training_time_s = 12.5;
  card.metrics = Json{{"val", {{"jpe_cm", 1.0}}}};
  auto dir = test::temp_dir("solver_model");
  write_model_files(dir, card, random_solver_weights(card.config));
  auto files = read_model_files(dir);
  EXPECT_EQ(files.card.config.marker_names, card.config.marker_names);
  EXPECT_EQ(files.card.config.parents, card.config.parents);
  EXPECT_EQ(files.card.command, card.command);
  ASSERT_EQ(files.card.config.rest_markers.size(), card.config.rest_markers.size());
  for (size_t i = 0; i < card.config.rest_markers.size(); ++i)
    EXPECT_EQ(files.card.config.rest_markers[i], card.config.rest_markers[i]);  // exact JSON round trip
  EXPECT_TRUE(files.weights.count("rest_markers"));
  EXPECT_TRUE(files.weights.count("reference_indices"));
  auto card_json = load_json(model_card_path(dir));
  EXPECT_EQ(card_json["architecture"]["reference_markers"].size(), 4u);
  auto model = SolverModel::load(dir);
  EXPECT_EQ(model.num_markers(), 10);
  EXPECT_EQ(model.num_joints(), 6);
}

TEST(ModelFiles, MissingOrMisshapenParameterIsNamed) {
  ModelCard card;
  card.config = tiny_config();
  auto w = random_solver_weights(card.config);
  w.erase("position.blocks.1.fc2.bias");
  try {
    SolverModel::from_weights(card, w);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("position.blocks.1.fc2.bias"), std::string::npos);
  }
  w = random_solver_weights(card.config);
  std::vector<float> v(5, 0.f);
  w["rotation.head.bias"] = NpyArray::from_floats({5}, v.data());
  EXPECT_THROW(SolverModel::from_weights(card, w), Error);
  EXPECT_THROW(read_model_files(test::temp_dir("solver_none")), Error);
}

TEST(ModelFiles, SetLayoutCentresRestMarkers) {
  auto layout = MarkerLayout::builtin("cmu41");
  std::vector<Vec3> rest;
  for (int k = 0; k < layout.size(); ++k) rest.emplace_back(k * 0.01 + 5, -k * 0.02, 1.0 + 0.001 * k * k);
  SolverConfig c = tiny_config();
  c.set_layout(layout, rest);
  EXPECT_EQ(c.num_markers(), 41);
  EXPECT_EQ(c.reference_indices.size(), 6u);
  EXPECT_NEAR(median_centre(c.rest_markers).norm(), 0.0, 1e-12);
}

// ---- relative rotation inputs ----

// Joints 0 (root) -> 1 -> {2, 3}; 4 markers anchored on joints 0, 1, 3, 3.
SolverConfig hand_made_chain(bool joint_markers) {
  SolverConfig c = tiny_config();
  c.marker_names = {"A", "B", "C", "D"};
  c.rest_markers.resize(4);
  c.reference_indices = {0, 1, 2, 3};
  c.parents = {-1, 0, 1, 1};
  c.joint_names = {"J0", "J1", "J2", "J3"};
  c.rotation_relative = true;
  c.rotation_joint_markers = joint_markers;
  c.marker_anchors = {0, 1, 3, 3};
  return c;
}

TEST(RotationFeatures, HandMadeChainGivesSegmentVectors) {
  const SolverConfig c = hand_made_chain(false);
  const RotationFeatureLayout l = rotation_feature_layout(c);
  ASSERT_EQ(l.max_children, 2);
  ASSERT_EQ(l.marker_dim, 6);
  ASSERT_EQ(l.joint_dim, 12);
  const std::vector<float> p = {0, 0, 1, 0, 0, 2, 1, 0, 2, 0, 1, 3};  // J0..J3
  const std::vector<float> m = {0.5f, 0, 1, 0, 0.5f, 2, 0, 1, 3.5f, 9, 9, 9};
  std::vector<float> mf(4 * 6), jf(4 * 12);
  rotation_features(l, m.data(), p.data(), mf.data(), jf.data());
  // Marker 1 at (0, 0.5, 2) on joint 1 at (0, 0, 2).
  const std::vector<float> m1 = {0, 0.5f, 2, 0, 0.5f, 0};
  EXPECT_EQ(std::vector<float>(mf.begin() + 6, mf.begin() + 12), m1);
  // Root: parent vector 0, children J1 only (the second slot padded with 0).
  const std::vector<float> j0 = {0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0};
  EXPECT_EQ(std::vector<float>(jf.begin(), jf.begin() + 12), j0);
  // Joint 1: parent vector (0, 0, 1), children J2 - J1 = (1, 0, 0), J3 - J1 = (0, 1, 1).
  const std::vector<float> j1 = {0, 0, 2, 0, 0, 1, 1, 0, 0, 0, 1, 1};
  EXPECT_EQ(std::vector<float>(jf.begin() + 12, jf.begin() + 24), j1);
  // A leaf: parent vector only.
  const std::vector<float> j2 = {1, 0, 2, 1, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(std::vector<float>(jf.begin() + 24, jf.begin() + 36), j2);
}

TEST(RotationFeatures, JointMarkersGiveTheirVectors) {
  const SolverConfig c = hand_made_chain(true);  // markers 0 on J0, 1 on J1, 2 and 3 on J3
  const RotationFeatureLayout l = rotation_feature_layout(c);
  ASSERT_EQ(l.max_joint_markers, 2);
  ASSERT_EQ(l.joint_dim, 6 + 3 * 2 + 3 * 2);
  EXPECT_EQ(l.joint_markers, (std::vector<int>{0, -1, 1, -1, -1, -1, 2, 3}));
  const std::vector<float> p = {0, 0, 1, 0, 0, 2, 1, 0, 2, 0, 1, 3};
  const std::vector<float> m = {0.5f, 0, 1, 0, 0.5f, 2, 0, 1, 3.5f, 9, 9, 9};
  std::vector<float> mf(4 * 6), jf(4 * 18, 7.0f);  // padding must be written, not left
  rotation_features(l, m.data(), p.data(), mf.data(), jf.data());
  auto joint_markers_of = [&](int j) {
    return std::vector<float>(jf.begin() + 18 * j + 12, jf.begin() + 18 * j + 18);
  };
  EXPECT_EQ(joint_markers_of(0), (std::vector<float>{0.5f, 0, 0, 0, 0, 0}));  // A - J0, padding
  EXPECT_EQ(joint_markers_of(2), (std::vector<float>(6, 0.0f)));             // no markers
  EXPECT_EQ(joint_markers_of(3), (std::vector<float>{0, 0, 0.5f, 9, 8, 6}));  // C - J3, D - J3
  // The first 12 numbers are the relative inputs, unchanged.
  EXPECT_EQ(std::vector<float>(jf.begin() + 18, jf.begin() + 30),
            (std::vector<float>{0, 0, 2, 0, 0, 1, 1, 0, 0, 0, 1, 1}));
  // Card round trip; an old card reads without; it needs the relative inputs.
  const Json j = c.to_json();
  EXPECT_TRUE(SolverConfig::from_json(j).rotation_joint_markers);
  Json old = j;
  old.erase("rotation_joint_markers");
  EXPECT_FALSE(SolverConfig::from_json(old).rotation_joint_markers);
  Json bad = j;
  bad["rotation_relative"] = false;
  try {
    SolverConfig::from_json(bad, "card.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rotation_joint_markers"), std::string::npos) << e.what();
  }
}

TEST(RotationFeatures, PositionsOnlyWhenOff) {
  const RotationFeatureLayout l = rotation_feature_layout(tiny_config());
  EXPECT_FALSE(l.relative);
  EXPECT_EQ(l.marker_dim, 3);
  EXPECT_EQ(l.joint_dim, 3);
}

TEST(RotationFeatures, AnchorsComeFromTheLayoutSegments) {
  const SolverModel shipped = SolverModel::load(test::source_dir() / "models" / "default");
  SolverConfig c = shipped.config();
  c.set_relative_rotation_inputs(MarkerLayout::builtin("cmu41"));
  ASSERT_TRUE(c.rotation_relative);
  auto anchor_of = [&](const std::string& marker) {
    const auto k = std::find(c.marker_names.begin(), c.marker_names.end(), marker) - c.marker_names.begin();
    return c.joint_names.at(static_cast<size_t>(c.marker_anchors.at(static_cast<size_t>(k))));
  };
  EXPECT_EQ(anchor_of("LWRA"), "LeftForeArm");
  EXPECT_EQ(anchor_of("RFIN"), "RightHand");
  EXPECT_EQ(anchor_of("LFWT"), "Hips");
  EXPECT_EQ(anchor_of("RHEE"), "RightFoot");
  // Card round trip keeps them; a card with a bad anchor names it.
  ModelCard card;
  card.config = c;
  const Json j = card.config.to_json();
  const SolverConfig back = SolverConfig::from_json(j);
  EXPECT_TRUE(back.rotation_relative);
  EXPECT_EQ(back.marker_anchors, c.marker_anchors);
  Json bad = j;
  bad["marker_anchors"][3] = 99;
  try {
    SolverConfig::from_json(bad, "card.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("card.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("RBHD"), std::string::npos) << e.what();
  }
  bad = j;
  bad.erase("marker_anchors");
  EXPECT_THROW(SolverConfig::from_json(bad, "card.json"), Error);
  // An old card (no keys) reads positions only.
  bad = j;
  bad.erase("rotation_relative");
  bad.erase("marker_anchors");
  bad.erase("rotation_joint_markers");
  EXPECT_FALSE(SolverConfig::from_json(bad).rotation_relative);
  // A skeleton without the layout's segments is refused by name.
  SolverConfig renamed = shipped.config();
  renamed.joint_names[4] = "Foot";  // LeftFoot
  try {
    renamed.set_relative_rotation_inputs(MarkerLayout::builtin("cmu41"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("LeftFoot"), std::string::npos) << e.what();
  }
}

TEST(RotationFeatures, RelativeModelLoadsAndSolves) {
  ModelCard card;
  card.config = tiny_config();
  card.config.rotation_relative = true;
  for (int k = 0; k < card.config.num_markers(); ++k) card.config.marker_anchors.push_back(k % 6);
  const auto w = random_solver_weights(card.config);
  EXPECT_EQ(w.at("rotation.marker_embed_in.weight").shape, (std::vector<size_t>{static_cast<size_t>(card.config.width), 6}));
  const SolverModel model = SolverModel::from_weights(card, w);
  // Weights of a positions-only model do not fit (embed_in is 3 wide).
  ModelCard plain = card;
  plain.config.rotation_relative = false;
  EXPECT_THROW(SolverModel::from_weights(card, random_solver_weights(plain.config)), Error);
  std::vector<Vec3f> x;
  for (int k = 0; k < model.num_markers(); ++k) x.push_back(card.config.rest_markers[k].cast<float>());
  std::vector<std::uint8_t> v(x.size(), 1);
  SolverModel::Output out;
  SolverModel::Workspace ws;
  model.solve(x.data(), v.data(), out, ws);
  ASSERT_TRUE(out.valid);
  for (const auto& q : out.joint_rotations) EXPECT_NEAR(q.norm(), 1.0, 1e-5);
}

// ---- Eigen inference ----

struct Frames {
  std::vector<Vec3f> markers;
  std::vector<std::uint8_t> visible;
};
Frames random_frames(int n, int K, unsigned seed, double p_occ = 0.3) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0, 0.4f);
  std::bernoulli_distribution occ(p_occ);
  Frames f;
  for (int i = 0; i < n * K; ++i) {
    f.markers.emplace_back(g(rng) + 2.0f, g(rng) - 1.0f, g(rng) + 1.0f);
    f.visible.push_back(occ(rng) ? 0 : 1);
  }
  return f;
}

TEST(SolverModel, BaselineArchModelIsRefusedByName) {
  ModelCard card;
  card.config = tiny_config();
  auto dir = test::temp_dir("solver_model_arch");
  write_model_files(dir, card, random_solver_weights(card.config));
  EXPECT_NO_THROW(SolverModel::load(dir));  // no arch = openmocap
  card.extra["arch"] = "denoiser";
  write_model_files(dir, card, random_solver_weights(card.config));
  try {
    SolverModel::load(dir);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("'denoiser' model"), std::string::npos) << w;
    EXPECT_NE(w.find("model.json"), std::string::npos) << w;
  }
}

TEST(SolverModel, BatchedEqualsSingleFrameAndWorkspaceIsReused) {
  ModelCard card;
  card.config = tiny_config();
  auto model = SolverModel::from_weights(card, random_solver_weights(card.config));
  const int K = 10, n = 5;
  auto fr = random_frames(n, K, 9);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> batch;
  model.solve_batch(fr.markers.data(), fr.visible.data(), n, batch, ws);
  SolverModel::Output one;
  for (int f = 0; f < n; ++f) {
    model.solve(fr.markers.data() + f * K, fr.visible.data() + f * K, one, ws);
    ASSERT_TRUE(one.valid);
    for (int j = 0; j < 6; ++j) {
      EXPECT_LT((one.joints[j] - batch[f].joints[j]).norm(), 1e-5);
      EXPECT_LT(one.joint_rotations[j].angularDistance(batch[f].joint_rotations[j]), 1e-4);
    }
    for (int k = 0; k < K; ++k) EXPECT_LT((one.markers[k] - batch[f].markers[k]).norm(), 1e-5);
  }
  // Same input twice with the same workspace: identical output, no growth.
  model.solve(fr.markers.data(), fr.visible.data(), one, ws);
  const float* before = ws.X.data();
  SolverModel::Output two;
  model.solve(fr.markers.data(), fr.visible.data(), two, ws);
  EXPECT_EQ(before, ws.X.data());
  EXPECT_EQ(one.joints, two.joints);
}

// keep_visible_m: a visible marker the net moves less than the threshold
// comes back exactly as observed, the others as the net put them; occluded
// markers are always the net's. The card key round-trips; a negative one is
// refused.
TEST(SolverModel, KeepVisibleReturnsBarelyMovedMarkersAsObserved) {
  ModelCard card;
  card.config = tiny_config();
  const auto w = random_solver_weights(card.config);
  const int K = 10, n = 8;
  auto fr = random_frames(n, K, 11);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> net, kept;
  SolverModel::from_weights(card, w).solve_batch(fr.markers.data(), fr.visible.data(), n, net, ws);
  std::vector<double> moved;
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < K; ++k)
      if (fr.visible[f * K + k]) moved.push_back((net[f].markers[k] - fr.markers[f * K + k].cast<double>()).norm());
  std::sort(moved.begin(), moved.end());
  card.config.keep_visible_m = moved[moved.size() / 2];  // about half are kept
  const SolverModel model = SolverModel::from_weights(card, w);
  model.solve_batch(fr.markers.data(), fr.visible.data(), n, kept, ws);
  int as_observed = 0, visible = 0;
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < K; ++k) {
      const Vec3 in = fr.markers[f * K + k].cast<double>();
      const bool keep = fr.visible[f * K + k] && (net[f].markers[k] - in).norm() < card.config.keep_visible_m;
      EXPECT_EQ(kept[f].markers[k], keep ? in : net[f].markers[k]) << f << " " << k;
      as_observed += keep;
      visible += fr.visible[f * K + k];
    }
  EXPECT_GT(as_observed, 0);
  EXPECT_LT(as_observed, visible);
  // The position net's joints are the same; the rotations read the kept markers.
  EXPECT_EQ(kept[0].joints, net[0].joints);
  EXPECT_GT(kept[0].joint_rotations[1].angularDistance(net[0].joint_rotations[1]), 1e-6);

  EXPECT_DOUBLE_EQ(ModelCard::from_json(card.to_json()).config.keep_visible_m, card.config.keep_visible_m);
  Json old = card.to_json();
  old["architecture"].erase("keep_visible_m");
  EXPECT_EQ(ModelCard::from_json(old).config.keep_visible_m, 0.0);
  card.config.keep_visible_m = -0.01;
  EXPECT_THROW(SolverModel::from_weights(card, w), Error);
}

TEST(SolverModel, AllMissingFrameIsFlaggedAndNanIsMissing) {
  ModelCard card;
  card.config = tiny_config();
  auto model = SolverModel::from_weights(card, random_solver_weights(card.config));
  const int K = 10;
  auto fr = random_frames(3, K, 4, 0.0);
  for (int k = 0; k < K; ++k) fr.visible[K + k] = 0;  // frame 1: nothing visible
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // frame 2: marker 0 NaN (flagged visible) must act as occluded.
  fr.markers[2 * K] = Vec3f(nan, 0, 0);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> out;
  model.solve_batch(fr.markers.data(), fr.visible.data(), 3, out, ws);
  EXPECT_TRUE(out[0].valid);
  EXPECT_FALSE(out[1].valid);
  EXPECT_EQ(out[1].num_visible, 0);
  for (const auto& p : out[1].joints) EXPECT_TRUE(p.isZero());
  ASSERT_TRUE(out[2].valid);
  EXPECT_EQ(out[2].num_visible, K - 1);
  for (const auto& p : out[2].joints) EXPECT_TRUE(p.allFinite());
  for (const auto& p : out[2].markers) EXPECT_TRUE(p.allFinite());
  // Same as marking it occluded explicitly.
  std::vector<std::uint8_t> vis(fr.visible.begin() + 2 * K, fr.visible.begin() + 3 * K);
  vis[0] = 0;
  std::vector<Vec3f> m(fr.markers.begin() + 2 * K, fr.markers.begin() + 3 * K);
  m[0] = Vec3f(123, 456, 789);
  SolverModel::Output o;
  model.solve(m.data(), vis.data(), o, ws);
  for (int j = 0; j < 6; ++j) EXPECT_LT((o.joints[j] - out[2].joints[j]).norm(), 1e-6);
  // Fewer than min_visible usable markers: flagged.
  SolveOptions opt;
  opt.min_visible = 10;
  model.solve(m.data(), vis.data(), o, ws, opt);
  EXPECT_FALSE(o.valid);
}

TEST(SolverModel, RotationsAreProperAndLocalRotationsComposeBack) {
  ModelCard card;
  card.config = tiny_config();
  card.config.use_joint_tokens = false;
  auto model = SolverModel::from_weights(card, random_solver_weights(card.config));
  auto fr = random_frames(1, 10, 2);
  SolverModel::Workspace ws;
  SolverModel::Output o;
  model.solve(fr.markers.data(), fr.visible.data(), o, ws);
  ASSERT_TRUE(o.valid);
  EXPECT_NEAR(o.alignment.R.determinant(), 1.0, 1e-9);
  std::vector<Quat> local;
  model.local_rotations(o, local);
  Quat w = local[0];
  for (int j = 1; j < 6; ++j) {
    w = w * local[j];
    EXPECT_LT(w.angularDistance(o.joint_rotations[j]), 1e-6);
  }
}

TEST(SolverModel, MirrorRotationIsTheReflectionConjugate) {
  Mat3 S = Mat3::Identity();
  S(0, 0) = -1;
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (int i = 0; i < 20; ++i) {
    const Quat q = Quat(g(rng), g(rng), g(rng), g(rng)).normalized();
    const Mat3 expect = S * q.toRotationMatrix() * S;
    EXPECT_LT((mirror_rotation_x(q).toRotationMatrix() - expect).norm(), 1e-12);
  }
}

// Each joint's left/right counterpart (index into c.joint_names).
std::vector<int> mirror_joint_map(const SolverConfig& c) {
  std::vector<int> mj(c.joint_names.size());
  for (size_t j = 0; j < mj.size(); ++j)
    mj[j] = static_cast<int>(std::find(c.joint_names.begin(), c.joint_names.end(),
                                       mirror_joint_name(c.joint_names[j])) - c.joint_names.begin());
  return mj;
}

// Frames of T-pose markers with noise, some hidden, moved along x.
struct NoisyTPose {
  std::vector<Vec3f> markers;
  std::vector<std::uint8_t> visible;
};
NoisyTPose noisy_t_pose(const SolverConfig& c, int n, unsigned seed) {
  const int K = c.num_markers();
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 0.02);
  std::bernoulli_distribution occ(0.2);
  NoisyTPose t;
  t.markers.resize(static_cast<size_t>(n) * K);
  t.visible.resize(static_cast<size_t>(n) * K);
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < K; ++k) {
      t.markers[f * K + k] = (c.rest_markers[k] + Vec3(g(rng) + 0.3 * f, g(rng), g(rng) + 1.0)).cast<float>();
      t.visible[f * K + k] = occ(rng) ? 0 : 1;
    }
  return t;
}

TEST(SolverModel, MirrorAverageIsTheMeanOfTheUnmirroredMirrorSolution) {
  const SolverModel model = SolverModel::load(test::source_dir() / "models" / "default");
  ASSERT_TRUE(model.can_mirror());
  const auto& c = model.config();
  const int K = c.num_markers(), J = c.num_joints(), n = 4;
  const MarkerLayout layout = MarkerLayout::builtin(c.layout);
  const std::vector<int> mj = mirror_joint_map(c);
  // T-pose markers with noise, some hidden; frame 3 has nothing visible.
  NoisyTPose in = noisy_t_pose(c, n, 8);
  for (int k = 0; k < K; ++k) in.visible[3 * K + k] = 0;
  const std::vector<Vec3f>& x = in.markers;
  const std::vector<std::uint8_t>& v = in.visible;
  std::vector<Vec3f> px(n * K);
  std::vector<std::uint8_t> pv(n * K);
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < K; ++k) {
      const Vec3f& s = x[f * K + layout.mirror_index(k)];
      px[f * K + k] = Vec3f(-s.x(), s.y(), s.z());
      pv[f * K + k] = v[f * K + layout.mirror_index(k)];
    }
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> plain, mirrored, avg, avg_of_mirror;
  // The averaging alone; the card's segment refinement after it is checked below.
  SolveOptions unrefined;
  unrefined.segment_refine = false;
  unrefined.mirror_rotation = MirrorRotation::off;  // the whole-solve average alone
  model.solve_batch(x.data(), v.data(), n, plain, ws, unrefined);
  model.solve_batch(px.data(), pv.data(), n, mirrored, ws, unrefined);
  SolveOptions o = unrefined;
  o.mirror_average = true;
  model.solve_batch(x.data(), v.data(), n, avg, ws, o);
  model.solve_batch(px.data(), pv.data(), n, avg_of_mirror, ws, o);
  auto unmirror = [](const Vec3& p) { return Vec3(-p.x(), p.y(), p.z()); };
  for (int f = 0; f < 3; ++f) {
    ASSERT_TRUE(avg[f].valid);
    double moved = 0;
    for (int j = 0; j < J; ++j) {
      const Vec3 expect = 0.5 * (plain[f].joints[j] + unmirror(mirrored[f].joints[mj[j]]));
      EXPECT_LT((avg[f].joints[j] - expect).norm(), 1e-9) << "frame " << f << " joint " << j;
      moved += (avg[f].joints[j] - plain[f].joints[j]).norm();
      // The average lies between the two rotations.
      const Quat a = plain[f].joint_rotations[j], b = mirror_rotation_x(mirrored[f].joint_rotations[mj[j]]);
      EXPECT_NEAR(avg[f].joint_rotations[j].angularDistance(a) + avg[f].joint_rotations[j].angularDistance(b),
                  a.angularDistance(b), 1e-6);
      // Mirroring the input mirrors the averaged solution.
      EXPECT_LT((avg_of_mirror[f].joints[mj[j]] - unmirror(avg[f].joints[j])).norm(), 1e-5);
      EXPECT_LT(avg_of_mirror[f].joint_rotations[mj[j]].angularDistance(mirror_rotation_x(avg[f].joint_rotations[j])),
                1e-4);
    }
    EXPECT_GT(moved, 1e-4);  // the two solutions differ, so averaging did something
    for (int k = 0; k < K; ++k) {
      const Vec3 expect = 0.5 * (plain[f].markers[k] + unmirror(mirrored[f].markers[layout.mirror_index(k)]));
      EXPECT_LT((avg[f].markers[k] - expect).norm(), 1e-9);
    }
  }
  // With the shipped card's refinement: the averaged solution, then refined.
  ASSERT_FALSE(model.segment_refiner().empty());
  SolveOptions refined_options;
  refined_options.mirror_average = true;
  refined_options.mirror_rotation = MirrorRotation::off;
  std::vector<SolverModel::Output> refined;
  model.solve_batch(x.data(), v.data(), n, refined, ws, refined_options);
  for (int f = 0; f < 3; ++f) {
    std::vector<Quat> expect = avg[f].joint_rotations;
    model.segment_refiner().refine(avg[f].joints, avg[f].markers, expect);
    for (int j = 0; j < J; ++j) EXPECT_LT(refined[f].joint_rotations[j].angularDistance(expect[j]), 1e-9) << j;
  }
  EXPECT_FALSE(avg[3].valid);
  for (const auto& p : avg[3].joints) EXPECT_TRUE(p.isZero());
}

TEST(SolverModel, MirrorRotationAveragesTheRotationNetOnTheMirroredSolution) {
  const SolverModel model = SolverModel::load(test::source_dir() / "models" / "default");
  ASSERT_TRUE(model.can_mirror());
  const auto& c = model.config();
  const int K = c.num_markers(), J = c.num_joints(), n = 3;
  const MarkerLayout layout = MarkerLayout::builtin(c.layout);
  const std::vector<int> mj = mirror_joint_map(c);
  const NoisyTPose in = noisy_t_pose(c, n, 9);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> plain, averaged;
  SolveOptions off;
  off.segment_refine = false;
  off.mirror_rotation = MirrorRotation::off;
  SolveOptions on = off;
  on.mirror_rotation = MirrorRotation::on;
  EXPECT_FALSE(model.mirrors_rotation(off));
  EXPECT_TRUE(model.mirrors_rotation(on));
  model.solve_batch(in.markers.data(), in.visible.data(), n, plain, ws, off);
  model.solve_batch(in.markers.data(), in.visible.data(), n, averaged, ws, on);
  auto unmirror = [](const Vec3& p) { return Vec3(-p.x(), p.y(), p.z()); };
  const std::vector<Vec3> reference = c.reference_markers();
  SolverModel::Workspace ws2;
  for (int f = 0; f < n; ++f) {
    ASSERT_TRUE(plain[f].valid && averaged[f].valid);
    // The position net ran once: joints and markers as the plain solve's.
    for (int j = 0; j < J; ++j) EXPECT_EQ(averaged[f].joints[j], plain[f].joints[j]);
    for (int k = 0; k < K; ++k) EXPECT_EQ(averaged[f].markers[k], plain[f].markers[k]);
    // The rotation net on the mirror image of the solved frame, by hand.
    std::vector<Vec3> pm(K), pj(J);
    for (int k = 0; k < K; ++k) pm[k] = unmirror(plain[f].markers[layout.mirror_index(k)]);
    for (int j = 0; j < J; ++j) pj[j] = unmirror(plain[f].joints[mj[j]]);
    const RigidTransform A = align_to_reference(pm, c.reference_indices, reference);
    std::vector<float> am(K * 3), aj(J * 3), six(J * 6);
    for (int k = 0; k < K; ++k)
      for (int x = 0; x < 3; ++x) am[k * 3 + x] = static_cast<float>((A * pm[k])[x]);
    for (int j = 0; j < J; ++j)
      for (int x = 0; x < 3; ++x) aj[j * 3 + x] = static_cast<float>((A * pj[j])[x]);
    model.rotation_forward(am.data(), aj.data(), 1, six.data(), ws2);
    double moved = 0;
    for (int j = 0; j < J; ++j) {
      Rot6 s6;
      for (int x = 0; x < 6; ++x) s6[x] = six[j * 6 + x];
      // Joint j of the mirror image is joint mj[j] of the frame.
      const Quat b = mirror_rotation_x(Quat(A.R.transpose() * rotation_from_6d(s6)).normalized());
      const Quat& a = plain[f].joint_rotations[mj[j]];
      const Quat& got = averaged[f].joint_rotations[mj[j]];
      // 1e-5 rad (6e-4 deg): the net runs in float32, and the by-hand pass
      // casts its aligned inputs at another point than the solver does.
      EXPECT_NEAR(got.angularDistance(a) + got.angularDistance(b), a.angularDistance(b), 1e-5) << j;
      EXPECT_NEAR(got.angularDistance(a), got.angularDistance(b), 1e-5) << j;  // the midpoint
      moved += got.angularDistance(a);
    }
    EXPECT_GT(moved, 1e-3);  // the two rotations differ, so averaging did something
  }
  // The card's choice: "mirror_rotation" round-trips and is what card mode runs.
  ModelCard card = model.card();
  card.mirror_rotation = true;
  EXPECT_TRUE(ModelCard::from_json(card.to_json()).mirror_rotation);
  Json old = card.to_json();
  old.erase("mirror_rotation");  // cards from before the key
  EXPECT_FALSE(ModelCard::from_json(old).mirror_rotation);
  const SolverModel with = SolverModel::from_weights(card, read_npz(test::source_dir() / "models" / "default" / "model.npz"));
  SolveOptions by_card = off;
  by_card.mirror_rotation = MirrorRotation::card;
  EXPECT_TRUE(with.mirrors_rotation(by_card));
  std::vector<SolverModel::Output> from_card;
  with.solve_batch(in.markers.data(), in.visible.data(), n, from_card, ws, by_card);
  for (int f = 0; f < n; ++f)
    for (int j = 0; j < J; ++j)
      EXPECT_LT(from_card[f].joint_rotations[j].angularDistance(averaged[f].joint_rotations[j]), 1e-9);
  card.mirror_rotation = false;
  const SolverModel without = SolverModel::from_weights(card, read_npz(test::source_dir() / "models" / "default" / "model.npz"));
  EXPECT_FALSE(without.mirrors_rotation(by_card));
  Json bad = card.to_json();
  bad["mirror_rotation"] = "yes";
  EXPECT_THROW(ModelCard::from_json(bad), Error);
  EXPECT_EQ(parse_mirror_rotation("on"), MirrorRotation::on);
  EXPECT_EQ(parse_mirror_rotation("card"), MirrorRotation::card);
  EXPECT_THROW(parse_mirror_rotation("sideways"), Error);
}

TEST(SolverModel, MirrorAverageWithoutALeftRightMapIsAnError) {
  ModelCard card;
  card.config = tiny_config();
  auto model = SolverModel::from_weights(card, random_solver_weights(card.config));
  EXPECT_FALSE(model.can_mirror());
  auto fr = random_frames(2, 10, 1);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> out;
  SolveOptions o;
  o.mirror_average = true;
  EXPECT_THROW(model.solve_batch(fr.markers.data(), fr.visible.data(), 2, out, ws, o), Error);
  EXPECT_NO_THROW(model.solve_batch(fr.markers.data(), fr.visible.data(), 2, out, ws));
  SolveOptions r;
  r.mirror_rotation = MirrorRotation::on;
  EXPECT_THROW(model.solve_batch(fr.markers.data(), fr.visible.data(), 2, out, ws, r), Error);
  // A card that asks for it cannot be loaded without a left/right map.
  card.mirror_rotation = true;
  EXPECT_THROW(SolverModel::from_weights(card, random_solver_weights(card.config)), Error);
}

}  // namespace
}  // namespace omc
