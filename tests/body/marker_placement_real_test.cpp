// Marker placement against real data: CMU 01_01 (C3D markers of the take
// and the ASF/AMC solve of the same frames). For every marker, the median
// distance from the real marker to its dominant joint (the one our placement
// binds it to) is compared with the same distance on our body (MakeHuman,
// procedural without data) of the subject's leg length. The table printed
// here is docs/RESULTS.md "## Marker placement against CMU 01_01":
//   build/bin/test_body --gtest_filter='MarkerPlacementReal.*'
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/core/rigid.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "test_data.hpp"

using namespace omc;

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string bare_label(const std::string& label) {
  const auto c = label.rfind(':');
  return c == std::string::npos ? label : label.substr(c + 1);
}

double leg_length(const Skeleton& sk, const std::vector<Vec3>& rest) {
  return 0.5 * ((rest[sk.index_of("LeftFoot")] - rest[sk.index_of("LeftUpLeg")]).norm() +
                (rest[sk.index_of("RightFoot")] - rest[sk.index_of("RightUpLeg")]).norm());
}

TEST(MarkerPlacementReal, Cmu01_01MarkerToJointDistances) {
  OMC_REQUIRE_DATA();
  const auto c3d_path = test::data_path("markers/real/cmu/01_01.c3d");
  const auto amc_path = test::data_path("motions/cmu-asfamc/01_01.amc");
  if (!std::filesystem::exists(c3d_path) || !std::filesystem::exists(amc_path))
    GTEST_SKIP() << "CMU 01_01 not found";
  const MarkerSequence seq = read_c3d_markers(c3d_path);
  const MotionFile mf = read_motion(amc_path);
  ASSERT_EQ(seq.frames, mf.motion.frames) << "the C3D and the AMC are the same take, frame for frame";
  const MarkerLayout layout = MarkerLayout::builtin("cmu41");
  const int K = seq.marker_count();
  std::vector<int> to_layout(K, -1);
  for (int k = 0; k < K; ++k)
    if (auto i = layout.find(bare_label(seq.labels[k]))) to_layout[k] = *i;
  auto label_index = [&](const char* n) {
    for (int k = 0; k < K; ++k)
      if (bare_label(seq.labels[k]) == n) return k;
    return -1;
  };

  // --- World frames. Both readers give metres, Z up (the C3D is Z up already:
  // POINT:UNITS mm, no axis change). Estimate the C3D -> AMC world transform
  // from the pelvis: the LFWT/RFWT/LBWT/RBWT centroid rides on the root, so
  // Kabsch of the centroid track onto the Hips track gives the rotation; the
  // translation is then fitted jointly with the centroid's constant offset in
  // the root frame (c_amc = R c3d + t = hips + Q_hips o).
  const int stride = 4;
  int waist[4] = {label_index("LFWT"), label_index("RFWT"), label_index("LBWT"), label_index("RBWT")};
  for (int w : waist) ASSERT_GE(w, 0);
  std::vector<int> frames;
  std::vector<Pose> poses;
  std::vector<Vec3> centroid, hips;
  for (int f = 0; f < seq.frames; f += stride) {
    frames.push_back(f);
    poses.push_back(forward_kinematics(mf.skeleton, mf.motion, f));
    bool all = true;
    Vec3 c = Vec3::Zero();
    for (int w : waist) {
      all &= seq.is_visible(f, w);
      c += seq.at(f, w).cast<double>() / 4;
    }
    if (all) {
      centroid.push_back(c);
      hips.push_back(poses.back().positions[0]);
    }
  }
  ASSERT_GT(centroid.size(), 100u);
  const KabschResult kab = kabsch(centroid, hips);
  const Mat3 R = kab.transform.R;
  Vec3 t = Vec3::Zero();
  {
    Eigen::MatrixXd A(3 * centroid.size(), 6);
    Eigen::VectorXd b(3 * centroid.size());
    size_t i = 0;
    for (size_t n = 0; n < frames.size(); ++n) {
      const int f = frames[n];
      bool all = true;
      Vec3 c = Vec3::Zero();
      for (int w : waist) {
        all &= seq.is_visible(f, w);
        c += seq.at(f, w).cast<double>() / 4;
      }
      if (!all) continue;
      A.block<3, 3>(3 * i, 0) = Mat3::Identity();
      A.block<3, 3>(3 * i, 3) = -poses[n].rotations[0].toRotationMatrix();
      b.segment<3>(3 * i) = poses[n].positions[0] - R * c;
      ++i;
    }
    const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
    t = x.head<3>();
    std::printf("C3D -> AMC world: R =\n%8.5f %8.5f %8.5f\n%8.5f %8.5f %8.5f\n%8.5f %8.5f %8.5f\n", R(0, 0), R(0, 1),
                R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
    std::printf("t = %.4f %.4f %.4f m; pelvis centroid in the root frame %.4f %.4f %.4f m; Kabsch rms %.4f m\n",
                t.x(), t.y(), t.z(), x(3), x(4), x(5), kab.rms);
  }
  // Measured: a -90 degree turn about Z (c3d (x, y, z) -> amc (y, -x, z)) and
  // a translation under 1 cm.
  Mat3 Rz;
  Rz << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  const double angle_deg = std::acos(std::clamp(((Rz.transpose() * R).trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
  EXPECT_LT(angle_deg, 1.0);
  EXPECT_LT(t.norm(), 0.02);
  EXPECT_LT(kab.rms, 0.03);

  // --- Our body, with the subject's leg length.
  const std::vector<Vec3> asf_rest = mf.skeleton.rest_positions();
  const double leg_real = leg_length(mf.skeleton, asf_rest);
  BodyOptions options;
  options.makehuman_dir = test::data_path("body/makehuman");
  const bool mh = makehuman_available(options.makehuman_dir);
  auto model = make_body(mh ? BodyKind::MakeHuman : BodyKind::Procedural, options);
  auto leg_of = [&](double h) {
    BodyShape s;
    s.height = h;
    auto b = model->build(s);
    return std::make_pair(leg_length(b->skeleton, b->rest_joints), b);
  };
  // Leg length is close to linear in the height parameter: one secant step.
  const auto [l0, b0] = leg_of(0.5);
  const auto [l1, b1] = leg_of(1.0);
  const double h = std::clamp(0.5 + 0.5 * (leg_real - l0) / (l1 - l0), 0.0, 1.0);
  const auto [leg_ours, body] = leg_of(h);
  // Whatever the height parameter could not reach is a uniform scale.
  const double scale = leg_real / leg_ours;
  std::printf("subject 01 leg %.3f m; %s body height parameter %.3f: height %.3f m, leg %.3f m, residual scale %.4f\n",
              leg_real, mh ? "MakeHuman" : "procedural", h, body->height(), leg_ours, scale);
  EXPECT_NEAR(scale, 1.0, 0.05);
  const auto ours = attach_markers(*body, layout);

  // --- Per-marker distances.
  struct Row {
    std::string marker, joint;
    double real_cm, ours_cm, diff_cm;
    int samples;
  };
  std::vector<Row> rows;
  for (int k = 0; k < K; ++k) {
    const int i = to_layout[k];
    if (i < 0) continue;  // RBAC-1: an extra label, not in cmu41
    const int jb = ours[i].dominant_joint;
    const std::string jname = body->skeleton.name(jb);
    const int ja = mf.skeleton.index_of(jname);
    std::vector<double> d;
    for (size_t n = 0; n < frames.size(); ++n) {
      if (!seq.is_visible(frames[n], k)) continue;
      const Vec3 m = R * seq.at(frames[n], k).cast<double>() + t;
      d.push_back((m - poses[n].positions[ja]).norm());
    }
    ASSERT_GT(d.size(), frames.size() / 2) << seq.labels[k] << " is visible in most frames";
    const double real = median(d);
    const double mine = scale * (ours[i].rest_position - body->rest_joints[jb]).norm();
    rows.push_back({layout.marker(i).name, jname, real * 100, mine * 100, std::abs(real - mine) * 100, int(d.size())});
  }
  ASSERT_EQ(rows.size(), 41u);
  std::sort(rows.begin(), rows.end(), [&](const Row& a, const Row& b) {
    return *layout.find(a.marker) < *layout.find(b.marker);
  });
  std::printf("| marker | dominant joint | real median (cm) | ours (cm) | diff (cm) |\n|---|---|---:|---:|---:|\n");
  std::vector<double> diffs;
  for (const auto& r : rows) {
    std::printf("| %s | %s | %.1f | %.1f | %.1f |\n", r.marker.c_str(), r.joint.c_str(), r.real_cm, r.ours_cm,
                r.diff_cm);
    diffs.push_back(r.diff_cm);
  }
  const double med = median(diffs), mx = *std::max_element(diffs.begin(), diffs.end());
  std::printf("median |diff| %.2f cm, max %.2f cm over %zu markers\n", med, mx, rows.size());
  // Bounds. Limb and head markers: 8 cm. Markers riding on the spine chain
  // (LowerBack, Spine, Spine1, Neck): 13 cm, because the two rigs put those
  // joints in different places, not the markers: the CMU ASF's thorax starts
  // 23 cm above the root and its lowerneck at the shoulder line, MakeHuman's
  // Spine1 is 36 cm above the hips and its Neck 9 cm above the shoulder
  // line; the heights of C7, T10 and STRN above or below the shoulder line
  // (LeftArm/RightArm) agree within 2 cm (docs/RESULTS.md).
  EXPECT_LT(med, 3.0);
  EXPECT_LT(mx, 12.0);
  for (const auto& r : rows) {
    const bool spine = r.joint == "LowerBack" || r.joint == "Spine" || r.joint == "Spine1" || r.joint == "Neck";
    EXPECT_LT(r.diff_cm, spine ? 13.0 : 8.0) << r.marker << " on " << r.joint;
  }
}

}  // namespace
