// Neighbour fill: the rigid-body fill reproduces a rigidly moving occluded
// marker exactly, the two-marker rule with the previous orientation, gap
// interpolation is exact on linear motion, and what is left is held.
#include "openmocap/baselines/neighbour_fill.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "openmocap/core/error.hpp"

namespace omc {
namespace {

// One rigid segment of four markers (bone 0) and one lone marker (bone 1).
SubjectModel two_segments() {
  SubjectModel s;
  s.skeleton.add_joint("A", -1, Vec3::Zero());
  s.skeleton.add_joint("B", 0, Vec3(0, 0, 0.4));
  s.marker_names = {"a0", "a1", "a2", "a3", "b0"};
  s.marker_bone = {0, 0, 0, 0, 1};
  s.marker_offsets = {Vec3(0.1, 0, 0), Vec3(0, 0.12, 0.02), Vec3(-0.05, -0.04, 0.15), Vec3(0.03, 0.07, -0.1),
                      Vec3(0, 0.05, 0.1)};
  return s;
}

Mat3 rot(const Vec3& aa) { return Eigen::AngleAxisd(aa.norm(), aa.normalized()).toRotationMatrix(); }

TEST(NeighbourFill, RigidFillIsExactForARigidlyMovingMarker) {
  const SubjectModel s = two_segments();
  const int F = 20, K = 5;
  std::vector<Vec3> pos(F * K), truth(F * K);
  std::vector<std::uint8_t> vis(F * K, 1);
  for (int f = 0; f < F; ++f) {
    const Mat3 R = rot(Vec3(0.3 + 0.05 * f, -0.2, 0.1 * f));
    const Vec3 t(0.01 * f, 0.5, 1.0 - 0.02 * f);
    for (int k = 0; k < K; ++k) truth[f * K + k] = pos[f * K + k] = R * s.marker_offsets[k] + t;
    const bool a0_gap = f >= 5 && f < 15;           // a0 occluded for 10 frames
    if (a0_gap) vis[f * K + 0] = 0;
    if (f % 3 == 1 && !a0_gap) vis[f * K + 2] = 0;  // a2 now and then, never with a0
    if (f == 17) pos[f * K + 2] = Vec3::Constant(std::nan(""));  // visible but NaN: missing
  }
  NeighbourFillOptions o;
  o.max_gap_frames = 0;
  const NeighbourFillResult r = neighbour_fill(s, F, pos, vis, o);
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < 4; ++k) {
      const size_t i = f * K + k;
      EXPECT_TRUE(r.filled[i]);
      EXPECT_LT((r.positions[i] - truth[i]).norm(), 1e-9) << "frame " << f << " marker " << k;
      if (!vis[i] || !pos[i].allFinite()) { EXPECT_EQ(r.rule[i], FillRule::Rigid); }
    }
  EXPECT_EQ(r.rule[17 * K + 2], FillRule::Rigid);
  EXPECT_GT(r.count[static_cast<int>(FillRule::Rigid)], 10);
}

TEST(NeighbourFill, TwoMarkersWithThePreviousOrientation) {
  const SubjectModel s = two_segments();
  const int F = 2, K = 5;
  std::vector<Vec3> pos(F * K);
  std::vector<std::uint8_t> vis(F * K, 1);
  const Mat3 R0 = rot(Vec3(0.2, 0.1, -0.3));
  // Frame 1 turns about an axis perpendicular to a0-a1: the smallest
  // rotation taking the old a0->a1 direction onto the new one is that turn.
  const Vec3 d = R0 * (s.marker_offsets[1] - s.marker_offsets[0]);
  const Vec3 axis = d.cross(Vec3(0.3, -0.5, 0.8)).cross(d).normalized().cross(d).normalized();
  const Mat3 R1 = Eigen::AngleAxisd(0.25, axis).toRotationMatrix() * R0;
  for (int k = 0; k < K; ++k) {
    pos[k] = R0 * s.marker_offsets[k];
    pos[K + k] = R1 * s.marker_offsets[k] + Vec3(0.02, 0, 0);
  }
  vis[K + 2] = vis[K + 3] = 0;
  const NeighbourFillResult r = neighbour_fill(s, F, pos, vis);
  EXPECT_EQ(r.rule[K + 2], FillRule::RigidPrevious);
  EXPECT_LT((r.positions[K + 2] - pos[K + 2]).norm(), 1e-9);
  EXPECT_LT((r.positions[K + 3] - pos[K + 3]).norm(), 1e-9);
  NeighbourFillOptions o;
  o.two_marker_previous = false;
  o.hold = false;
  o.max_gap_frames = 0;
  EXPECT_EQ(neighbour_fill(s, F, pos, vis, o).rule[K + 2], FillRule::Unfilled);
}

TEST(NeighbourFill, GapInterpolationIsExactOnLinearMotion) {
  const SubjectModel s = two_segments();
  const int F = 40, K = 5, lone = 4;
  std::vector<Vec3> pos(F * K, Vec3::Zero());
  std::vector<std::uint8_t> vis(F * K, 0);
  const Vec3 p0(0.1, 0.2, 0.9), v(0.004, -0.002, 0.001);
  for (int f = 0; f < F; ++f) {
    pos[f * K + lone] = p0 + f * v;
    vis[f * K + lone] = !(f >= 10 && f < 16) && !(f >= 20 && f < 35);  // gaps of 6 and 15 frames
  }
  for (auto interp : {NeighbourFillOptions::Interpolation::Linear, NeighbourFillOptions::Interpolation::CubicHermite}) {
    NeighbourFillOptions o;
    o.interpolation = interp;
    o.max_gap_frames = 8;
    const NeighbourFillResult r = neighbour_fill(s, F, pos, vis, o);
    for (int f = 10; f < 16; ++f) {
      EXPECT_EQ(r.rule[f * K + lone], FillRule::Interpolated);
      EXPECT_LT((r.positions[f * K + lone] - pos[f * K + lone]).norm(), 1e-12);
    }
    // Too long to interpolate: held at the nearest observed sample.
    EXPECT_EQ(r.rule[21 * K + lone], FillRule::Held);
    EXPECT_LT((r.positions[21 * K + lone] - pos[19 * K + lone]).norm(), 1e-12);
    EXPECT_LT((r.positions[34 * K + lone] - pos[35 * K + lone]).norm(), 1e-12);
    // The rigid segment is never observed: unfilled, zero, not NaN.
    EXPECT_EQ(r.rule[0], FillRule::Unfilled);
    EXPECT_FALSE(r.filled[0]);
    EXPECT_EQ(r.positions[0], Vec3::Zero());
  }
}

TEST(NeighbourFill, BadInputIsAnError) {
  const SubjectModel s = two_segments();
  std::vector<Vec3> pos(10);
  std::vector<std::uint8_t> vis(9);
  EXPECT_THROW(neighbour_fill(s, 2, pos, vis), Error);
  NeighbourFillOptions o;
  o.max_gap_frames = -1;
  vis.resize(10);
  EXPECT_THROW(neighbour_fill(s, 2, pos, vis, o), Error);
}

}  // namespace
}  // namespace omc
