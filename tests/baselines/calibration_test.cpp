// Subject calibration: exact from ground truth; from markers alone it
// recovers a subject whose bones are scaled and whose markers are moved
// away from the template.
#include "openmocap/baselines/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rigid.hpp"
#include "synthetic_subject.hpp"

namespace omc {
namespace {

using test::synthetic_subject;

// A range-of-motion segment: every joint swings about three axes at its own
// frequencies (up to ~0.8 rad), the root walks and turns.
std::vector<IkPose> rom(int J, int frames) {
  std::vector<IkPose> r;
  for (int f = 0; f < frames; ++f) {
    IkPose p;
    const double t = f / 30.0;
    p.root = Vec3(0.2 * std::sin(t), 0.1 * t, 1.0 + 0.05 * std::sin(3 * t));
    for (int j = 0; j < J; ++j) {
      const Vec3 a(0.8 * std::sin(1.3 * t + j), 0.6 * std::sin(2.1 * t + 2 * j), 0.7 * std::sin(0.7 * t + 3 * j));
      p.local.push_back(Quat(Eigen::AngleAxisd(a.norm(), a.normalized())));
    }
    r.push_back(p);
  }
  return r;
}

// The true subject: template bones scaled by 0.9-1.1, markers moved by up to
// 1.5 cm per axis.
SubjectModel perturbed(const SubjectModel& tmpl, unsigned seed) {
  SubjectModel s = tmpl;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 1; j < s.joints(); ++j) s.skeleton.set_offset(j, (1.0 + 0.1 * u(rng)) * tmpl.skeleton.offset(j));
  for (auto& o : s.marker_offsets) o += 0.015 * Vec3(u(rng), u(rng), u(rng));
  return s;
}

TEST(Calibration, GroundTruthIsExactForRigidMarkers) {
  const SubjectModel tmpl = synthetic_subject(4);
  const SubjectModel truth = perturbed(tmpl, 5);
  const Take take = test::take_of(truth, rom(tmpl.joints(), 30));
  CalibrationOptions o;
  o.source = CalibrationOptions::Source::GroundTruth;
  const SubjectModel c = calibrate_subject(tmpl, take, o);
  for (int j = 0; j < c.joints(); ++j) EXPECT_LT((c.skeleton.offset(j) - truth.skeleton.offset(j)).norm(), 1e-9);
  for (int k = 0; k < c.markers(); ++k) {
    EXPECT_EQ(c.marker_bone[k], truth.marker_bone[k]);
    EXPECT_LT((c.marker_offsets[k] - truth.marker_offsets[k]).norm(), 1e-6);  // float markers
  }
}

TEST(Calibration, GroundTruthPicksTheBoneTheMarkerMovesWith) {
  SubjectModel tmpl = synthetic_subject(4);
  const SubjectModel truth = tmpl;
  const int lfore = tmpl.skeleton.index_of("LFore"), larm = tmpl.skeleton.index_of("LArm");
  int k0 = -1;
  for (int k = 0; k < tmpl.markers() && k0 < 0; ++k)
    if (tmpl.marker_bone[k] == lfore) k0 = k;
  tmpl.marker_bone[k0] = larm;  // the template guesses the wrong bone
  tmpl.bone_candidates[k0] = {larm, lfore};
  const Take take = test::take_of(truth, rom(tmpl.joints(), 30));
  CalibrationOptions o;
  o.source = CalibrationOptions::Source::GroundTruth;
  const SubjectModel c = calibrate_subject(tmpl, take, o);
  EXPECT_EQ(c.marker_bone[k0], lfore);
}

TEST(Calibration, FromMarkersRecoversBoneLengthsAndOffsets) {
  const SubjectModel tmpl = synthetic_subject(4);
  const SubjectModel truth = perturbed(tmpl, 9);
  const Take take = test::take_of(truth, rom(tmpl.joints(), 120));
  CalibrationOptions o;
  o.source = CalibrationOptions::Source::Markers;
  o.solve_frames = 30;
  const SubjectModel c = calibrate_subject(tmpl, take, o);
  EXPECT_EQ(c.report["source"], "markers");
  // Clean rigid markers of a subject the template can represent exactly
  // (per-bone scales): the joint centres are seen through the rotations, so
  // only the priors (one template pull against 30 frames of data) bias the
  // result: well under a millimetre; 2 mm leaves room for LM stopping early.
  double worst_len = 0, worst_off = 0, start_len = 0, start_off = 0;
  const auto lc = c.bone_lengths(), lt = truth.bone_lengths(), l0 = tmpl.bone_lengths();
  for (int j = 1; j < c.joints(); ++j) {
    worst_len = std::max(worst_len, std::abs(lc[j] - lt[j]));
    start_len = std::max(start_len, std::abs(l0[j] - lt[j]));
  }
  // Gauges: a leaf bone's frame (only its own markers see it), and the twist
  // of a one-child bone about the axis to its child, are fixed by the prior
  // nearest the template, not by the data. Offsets are compared up to the
  // rotation that keeps the joint and its child joints in place.
  for (int j = 0; j < c.joints(); ++j) {
    std::vector<Vec3> from{Vec3::Zero()}, to{Vec3::Zero()};
    std::vector<double> w{1e6};
    for (int ch : c.skeleton.children(j)) {
      from.push_back(c.skeleton.offset(ch));
      to.push_back(truth.skeleton.offset(ch));
      w.push_back(1e6);
    }
    std::vector<int> ks;
    for (int k = 0; k < c.markers(); ++k)
      if (c.marker_bone[k] == j) {
        from.push_back(c.marker_offsets[k]);
        to.push_back(truth.marker_offsets[k]);
        w.push_back(1.0);
        ks.push_back(k);
      }
    const Mat3 R = kabsch(from, to, w).transform.R;
    for (int k : ks) {
      worst_off = std::max(worst_off, (R * c.marker_offsets[k] - truth.marker_offsets[k]).norm());
      start_off = std::max(start_off, (tmpl.marker_offsets[k] - truth.marker_offsets[k]).norm());
    }
  }
  EXPECT_LT(worst_len, 2e-3) << "template was off by " << start_len;
  EXPECT_LT(worst_off, 2e-3) << "template was off by " << start_off;
  EXPECT_GT(start_len, 0.01);
  EXPECT_GT(start_off, 0.01);
}

TEST(Calibration, BadInputIsAnError) {
  const SubjectModel tmpl = synthetic_subject(4);
  Take take = test::take_of(tmpl, rom(tmpl.joints(), 5));
  take.gt_joints.clear();
  CalibrationOptions o;
  o.source = CalibrationOptions::Source::GroundTruth;
  EXPECT_THROW(calibrate_subject(tmpl, take, o), Error);
  o.source = CalibrationOptions::Source::Markers;
  Take none = take;
  std::fill(none.visible.begin(), none.visible.end(), 0);
  EXPECT_THROW(calibrate_subject(tmpl, none, o), Error);
  Take wrong = take;
  wrong.markers = 3;
  EXPECT_THROW(calibrate_subject(tmpl, wrong, o), Error);
}

}  // namespace
}  // namespace omc

namespace omc {
namespace {

TEST(Subject, WithMarkerBonesKeepsTheRestMarkers) {
  const SubjectModel s = test::synthetic_subject(4);
  std::vector<int> bones = s.marker_bone;
  bones[0] = s.skeleton.index_of("Spine");
  const SubjectModel m = with_marker_bones(s, bones);
  EXPECT_EQ(m.marker_bone[0], bones[0]);
  const auto a = s.rest_markers(), b = m.rest_markers();
  for (size_t k = 0; k < a.size(); ++k) EXPECT_LT((a[k] - b[k]).norm(), 1e-12);
  bones[1] = 99;
  EXPECT_THROW(with_marker_bones(s, bones), Error);
  bones.pop_back();
  EXPECT_THROW(with_marker_bones(s, bones), Error);
}

}  // namespace
}  // namespace omc
