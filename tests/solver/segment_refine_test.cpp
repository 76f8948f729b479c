// Segment refinement (solver/segment_refine.hpp): the Procrustes fit on a
// hand-made skeleton, the card entry, and its use by SolverModel.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/random_weights.hpp"
#include "openmocap/solver/segment_refine.hpp"
#include "openmocap/solver/solver_model.hpp"

namespace omc {
namespace {

double angle_deg(const Quat& a, const Quat& b) { return a.angularDistance(b) * 180.0 / M_PI; }

// root(0) -- hip(1, at the root, never rotates: "fixed") -- leg(2) -- foot(3)
//         `- spine(4)
// Markers: two on the root, one on the hip (joins the root's segment through
// the fixed joint), two on the leg, none on the foot.
struct HandMade {
  SolverConfig config;
  std::vector<Vec3> rest_joints;
};
HandMade hand_made() {
  HandMade h;
  SolverConfig& c = h.config;
  c.width = 16, c.depth = 1, c.heads = 2, c.rot_depth = 1, c.layout = "test";
  c.joint_names = {"root", "hip", "leg", "foot", "spine"};
  c.parents = {-1, 0, 1, 2, 0};
  h.rest_joints = {{0, 0, 1}, {0, 0, 1}, {0.1, 0, 0.95}, {0.12, 0.02, 0.5}, {0, -0.02, 1.15}};
  c.marker_names = {"R1", "R2", "H1", "L1", "L2"};
  c.marker_anchors = {0, 0, 1, 2, 2};
  c.rest_markers = {{-0.15, 0.1, 1.05}, {0.15, 0.1, 1.0}, {0.0, 0.12, 0.9}, {0.16, 0.05, 0.8}, {0.08, -0.06, 0.7}};
  c.reference_indices = {0, 1, 2, 3};
  c.rotation_relative = true;
  return h;
}

Quat random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

struct Pose {
  std::vector<Vec3> joints, markers;
  std::vector<Quat> world;
};
// Rigid forward kinematics from world rotations; the fixed hip keeps the
// root's rotation.
Pose pose_of(const HandMade& h, std::mt19937& rng) {
  const auto& c = h.config;
  Pose p;
  p.world = {random_rotation(rng), Quat::Identity(), random_rotation(rng), random_rotation(rng), random_rotation(rng)};
  p.world[1] = p.world[0];
  p.joints.resize(5);
  p.joints[0] = Vec3(0.3, -0.2, 1.1);
  for (int j = 1; j < 5; ++j) {
    const int q = c.parents[j];
    p.joints[j] = p.joints[q] + p.world[q] * (h.rest_joints[j] - h.rest_joints[q]);
  }
  for (int k = 0; k < c.num_markers(); ++k) {
    const int a = c.marker_anchors[k];
    p.markers.push_back(p.joints[a] + p.world[a] * (c.rest_markers[k] - h.rest_joints[a]));
  }
  return p;
}

SegmentRefineConfig refine_root_and_leg(double weight) {
  SegmentRefineConfig r;
  r.prior_weights = {{"root", weight}, {"leg", weight}};
  r.fixed_joints = {"hip"};
  return r;
}

TEST(SegmentRefine, ExactPointsGiveTheTrueRotationsAndFollowersCopyTheRoot) {
  const HandMade h = hand_made();
  std::mt19937 rng(3);
  const SegmentRefiner refiner(h.config, h.rest_joints, refine_root_and_leg(0.0));
  for (int trial = 0; trial < 5; ++trial) {
    const Pose p = pose_of(h, rng);
    std::vector<Quat> world(5);
    for (auto& q : world) q = random_rotation(rng);  // a network that is far off
    const std::vector<Quat> before = world;
    refiner.refine(p.joints, p.markers, world);
    EXPECT_LT(angle_deg(world[0], p.world[0]), 1e-6);
    EXPECT_LT(angle_deg(world[1], p.world[0]), 1e-6) << "the fixed hip follows the root";
    EXPECT_LT(angle_deg(world[2], p.world[2]), 1e-6);
    // Joints not named in the card keep the network's rotation.
    EXPECT_EQ(world[3].coeffs(), before[3].coeffs());
    EXPECT_EQ(world[4].coeffs(), before[4].coeffs());
  }
}

TEST(SegmentRefine, ThePriorWeightMovesTheFitTowardsTheNetwork) {
  const HandMade h = hand_made();
  std::mt19937 rng(4);
  const Pose p = pose_of(h, rng);
  const SegmentRefiner refiner(h.config, h.rest_joints, refine_root_and_leg(0.0));
  const Quat net = (Eigen::AngleAxisd(0.5, Vec3(1, 2, 3).normalized()) * p.world[2]).normalized();
  double last = -1.0;
  for (double w : {0.0, 0.1, 1.0, 10.0, 1e6}) {
    const Quat r = refiner.refine_joint(2, w, p.joints, p.markers, net);
    const double from_truth = angle_deg(r, p.world[2]);
    EXPECT_GT(from_truth, last - 1e-9) << "weight " << w;
    last = from_truth;
    if (w == 1e6) {
      EXPECT_LT(angle_deg(r, net), 1e-3);
    }
  }
  EXPECT_GT(last, 25.0);  // the network's own 28.6 deg error, almost all of it
}

TEST(SegmentRefine, ALineSegmentTakesItsTwistFromTheNetwork) {
  // The foot's segment is one point (the leg has it as child; the foot has
  // no child and no marker here, so make the leg's segment a line instead).
  HandMade h = hand_made();
  h.config.marker_anchors = {0, 0, 1, 0, 0};  // no marker on the leg: one child point
  std::mt19937 rng(5);
  const Pose p = pose_of(h, rng);
  SegmentRefineConfig rc;
  rc.prior_weights = {{"leg", 0.1}};
  const SegmentRefiner refiner(h.config, h.rest_joints, rc);
  const Vec3 axis = (h.rest_joints[3] - h.rest_joints[2]).normalized();
  // The network is right up to a twist about the bone plus a swing.
  const Quat twist(Eigen::AngleAxisd(0.4, axis));
  const Quat swing(Eigen::AngleAxisd(0.2, Vec3(0, 0, 1)));
  const Quat net = (swing * p.world[2] * twist).normalized();
  const Quat r = refiner.refine_joint(2, 0.1, p.joints, p.markers, net);
  const Vec3 bone = (p.joints[3] - p.joints[2]).normalized();
  const double swing_net = std::acos(std::clamp((net * axis).dot(bone), -1.0, 1.0));
  const double swing_ref = std::acos(std::clamp((r * axis).dot(bone), -1.0, 1.0));
  EXPECT_LT(swing_ref, 0.5 * swing_net) << "the bone direction comes from the points";
  // The twist is not in the points: it stays the network's, so the result is
  // about 0.4 rad from the truth, not back at it.
  EXPECT_GT(angle_deg(r, p.world[2]), 0.8 * 0.4 * 180.0 / M_PI);
}

TEST(SegmentRefine, BadConfigurationsAreNamed) {
  const HandMade h = hand_made();
  auto message = [&](const SegmentRefineConfig& rc) {
    try {
      SegmentRefiner r(h.config, h.rest_joints, rc);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  SegmentRefineConfig a;
  a.prior_weights = {{"elbow", 0.1}};
  EXPECT_NE(message(a).find("'elbow'"), std::string::npos) << message(a);
  SegmentRefineConfig b = refine_root_and_leg(0.1);
  b.prior_weights["hip"] = 0.1;
  EXPECT_NE(message(b).find("both refined and fixed"), std::string::npos) << message(b);
  SegmentRefineConfig c;
  c.fixed_joints = {"root"};
  EXPECT_NE(message(c).find("root joint"), std::string::npos) << message(c);
  SegmentRefineConfig d;
  d.prior_weights = {{"foot", 0.1}};  // no child, no marker
  EXPECT_NE(message(d).find("'foot' has no child joint or marker"), std::string::npos) << message(d);
  EXPECT_THROW(SegmentRefiner(h.config, std::vector<Vec3>(3), a), Error);
}

TEST(SegmentRefine, CardEntryRoundTripsAndBadWeightsAreRefused) {
  const SegmentRefineConfig r = refine_root_and_leg(0.3);
  const SegmentRefineConfig back = SegmentRefineConfig::from_json(r.to_json());
  EXPECT_EQ(back.prior_weights, r.prior_weights);
  EXPECT_EQ(back.fixed_joints, r.fixed_joints);
  Json bad = r.to_json();
  bad["prior_weights"]["leg"] = -1.0;
  try {
    SegmentRefineConfig::from_json(bad, "card.json");
    ADD_FAILURE() << "a negative weight was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("card.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("prior_weights.leg"), std::string::npos) << e.what();
  }
  // Through the model card: absent in old cards, kept when present.
  ModelCard card;
  card.config = hand_made().config;
  EXPECT_FALSE(card.to_json().contains("segment_refine"));
  card.segment_refine = r;
  const ModelCard again = ModelCard::from_json(card.to_json());
  EXPECT_EQ(again.segment_refine.prior_weights, r.prior_weights);
}

ModelCard refined_card() {
  const HandMade h = hand_made();
  ModelCard card;
  card.config = h.config;
  Json rest = Json::array();
  for (const auto& p : h.rest_joints) rest.push_back({p.x(), p.y(), p.z()});
  card.extra["rest_joints"] = rest;
  card.segment_refine = refine_root_and_leg(0.2);
  return card;
}

TEST(SegmentRefine, SolverModelAppliesTheCardsRefinementUnlessTurnedOff) {
  const ModelCard card = refined_card();
  const SolverModel model = SolverModel::from_weights(card, random_solver_weights(card.config));
  ASSERT_FALSE(model.segment_refiner().empty());
  std::mt19937 rng(6);
  const Pose p = pose_of(hand_made(), rng);
  std::vector<Vec3f> x;
  for (const auto& m : p.markers) x.push_back(m.cast<float>());
  std::vector<std::uint8_t> v(x.size(), 1);
  v[3] = 0;
  SolverModel::Workspace ws;
  SolverModel::Output plain, refined;
  SolveOptions off;
  off.segment_refine = false;
  model.solve(x.data(), v.data(), plain, ws, off);
  model.solve(x.data(), v.data(), refined, ws);
  ASSERT_TRUE(plain.valid && refined.valid);
  std::vector<Quat> expect = plain.joint_rotations;
  model.segment_refiner().refine(plain.joints, plain.markers, expect);
  for (int j = 0; j < 5; ++j) EXPECT_LT(angle_deg(refined.joint_rotations[j], expect[j]), 1e-9) << j;
  EXPECT_GT(angle_deg(refined.joint_rotations[0], plain.joint_rotations[0]), 1e-3);  // it did change
  EXPECT_EQ(refined.joint_rotations[3].coeffs(), plain.joint_rotations[3].coeffs());
  // Positions are untouched.
  for (int j = 0; j < 5; ++j) EXPECT_EQ(refined.joints[j], plain.joints[j]);
}

TEST(SegmentRefine, ACardWithoutRestJointsIsRefusedByName) {
  ModelCard card = refined_card();
  card.extra.erase("rest_joints");
  try {
    SolverModel::from_weights(card, random_solver_weights(card.config));
    ADD_FAILURE() << "loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rest_joints"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace omc
