// BVH reader/writer tests: inline files for channel handling, axes, units
// and errors; the real BVH corpus for auto scale and round trips.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

// Y-up, cm. Root at (1, 2, 3); child 10 cm up (+Y); grandchild 10 cm along
// +X with channels in an unusual order; End Site.
const char* kBvh = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Xrotation Zrotation Yrotation
    JOINT Arm
    {
      OFFSET 10 0 0
      CHANNELS 3 Yrotation Xrotation Zrotation
      End Site
      {
        OFFSET 5 0 0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 0 0 0 0 0 0 0 0 0
1 2 3 0 0 0 0 0 0 90 0 0
)";

template <class F>
Error expect_error(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no omc::Error thrown";
  return Error("none");
}

BvhReadOptions cm() {
  BvhReadOptions o;
  o.scale = 0.01;
  return o;
}

TEST(Bvh, ParsesHierarchyChannelsAndTiming) {
  const MotionFile mf = parse_bvh(kBvh, "t.bvh", cm());
  EXPECT_EQ(mf.format, "bvh");
  ASSERT_EQ(mf.skeleton.size(), 3);
  EXPECT_EQ(mf.original_names, (std::vector<std::string>{"Hips", "Spine", "Arm"}));
  EXPECT_EQ(mf.skeleton.parent(2), 1);
  EXPECT_DOUBLE_EQ(mf.motion.fps, 30.0);  // 0.0333333 s rounds to 30 fps
  EXPECT_EQ(mf.motion.frames, 2);
  EXPECT_DOUBLE_EQ(mf.scale_m_per_unit, 0.01);
  EXPECT_TRUE(mf.converted_from_y_up);
  // Y up -> Z up: (x, y, z) -> (x, -z, y).
  EXPECT_TRUE(mf.skeleton.offset(1).isApprox(Vec3(0, 0, 0.1)));
  EXPECT_TRUE(mf.skeleton.offset(2).isApprox(Vec3(0.1, 0, 0)));
  ASSERT_TRUE(mf.skeleton.has_end_site(2));
  EXPECT_TRUE(mf.skeleton.end_site(2).isApprox(Vec3(0.05, 0, 0)));
  EXPECT_TRUE(mf.motion.root_positions[0].isApprox(Vec3(0.01, -0.03, 0.02)));
}

TEST(Bvh, RotationsAreConjugatedToZUp) {
  const MotionFile mf = parse_bvh(kBvh, "t.bvh", cm());
  // Frame 1: Arm Yrotation 90 (file Y = world Z): the end site (+X) turns
  // to file -Z = world +Y.
  const Pose p = forward_kinematics(mf.skeleton, mf.motion, 1);
  const Vec3 tip = p.rotations[2] * mf.skeleton.end_site(2);
  EXPECT_TRUE(tip.isApprox(Vec3(0, 0.05, 0), 1e-12)) << tip.transpose();
  EXPECT_TRUE(Quat(mf.motion.rotation(1, 2)).isApprox(Quat(Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ())), 1e-12));
}

TEST(Bvh, ChannelOrderComposesLeftToRight) {
  std::string t = kBvh;
  t.replace(t.rfind("1 2 3 0 0 0 0 0 0 90 0 0"), 24, "1 2 3 30 40 50 10 20 35 15 25 45");
  BvhReadOptions o = cm();
  o.y_up = false;
  const MotionFile mf = parse_bvh(t, "t.bvh", o);
  EXPECT_FALSE(mf.converted_from_y_up);
  auto rad = [](double a, double b, double c) { return Vec3(deg2rad(a), deg2rad(b), deg2rad(c)); };
  const Mat3 root = euler_to_matrix(EulerOrder::parse("ZXY"), rad(30, 40, 50));
  const Mat3 spine = euler_to_matrix(EulerOrder::parse("XZY"), rad(10, 20, 35));
  const Mat3 arm = euler_to_matrix(EulerOrder::parse("YXZ"), rad(15, 25, 45));
  EXPECT_TRUE(mf.motion.rotation(1, 0).toRotationMatrix().isApprox(root, 1e-12));
  EXPECT_TRUE(mf.motion.rotation(1, 1).toRotationMatrix().isApprox(spine, 1e-12));
  EXPECT_TRUE(mf.motion.rotation(1, 2).toRotationMatrix().isApprox(arm, 1e-12));
}

TEST(Bvh, ConstantPositionChannelsReplaceOffsets) {
  std::string t = kBvh;
  t.replace(t.find("CHANNELS 3 Yrotation Xrotation Zrotation"), 40,
            "CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation");
  t.replace(t.find("1 2 3 0 0 0 0 0 0 0 0 0"), 23, "1 2 3 0 0 0 0 0 0 20 0 0 0 0 0");
  t.replace(t.find("1 2 3 0 0 0 0 0 0 90 0 0"), 24, "1 2 3 0 0 0 0 0 0 20 0 0 90 0 0");
  const MotionFile mf = parse_bvh(t, "t.bvh", cm());
  EXPECT_TRUE(mf.skeleton.offset(2).isApprox(Vec3(0.2, 0, 0)));
  EXPECT_TRUE(mf.notes.empty());
  // Changing over the take below a non-root joint: an error naming the joint.
  std::string v = t;
  v.replace(v.rfind("1 2 3 0 0 0 0 0 0 20 0 0"), 24, "1 2 3 0 0 0 0 0 0 25 0 0");
  Error e = expect_error([&] { parse_bvh(v, "t.bvh", cm()); });
  EXPECT_EQ(e.line(), 10);
  EXPECT_NE(std::string(e.what()).find("'Arm'"), std::string::npos) << e.what();
}

TEST(Bvh, StaticRootWithTranslatingChildIsFolded) {
  // Bandai layout: a root that never moves, and Hips carrying the motion.
  const char* text = R"(HIERARCHY
ROOT joint_Root
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Hips
  {
    OFFSET 0 90 0
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
    JOINT Spine
    {
      OFFSET 0 10 0
      CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 5 0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 0 0 0 0 0 1 90 2 0 0 0 0 10 0 0 0 0
0 0 0 0 0 0 3 91 4 0 0 0 0 10 0 0 0 0
)";
  const MotionFile mf = parse_bvh(text, "b.bvh", cm());
  ASSERT_EQ(mf.skeleton.size(), 2);
  EXPECT_EQ(mf.original_names[0], "Hips");
  ASSERT_EQ(mf.notes.size(), 1u);
  EXPECT_TRUE(mf.motion.root_positions[1].isApprox(Vec3(0.03, -0.04, 0.91)));
}

TEST(Bvh, FrameLineWithWrongCountNamesLineAndExpectedCount) {
  std::string t = kBvh;
  t.replace(t.rfind("90 0 0"), 6, "90 0");
  Error e = expect_error([&] { parse_bvh(t, "t.bvh"); });
  EXPECT_EQ(e.file(), "t.bvh");
  EXPECT_EQ(e.line(), 25);
  EXPECT_NE(std::string(e.what()).find("has 11 values, expected 12"), std::string::npos) << e.what();
  t = kBvh;
  t.replace(t.rfind("90 0 0"), 6, "90 0 0 7");
  e = expect_error([&] { parse_bvh(t, "t.bvh"); });
  EXPECT_EQ(e.line(), 25);
  EXPECT_NE(std::string(e.what()).find("has 13 values, expected 12"), std::string::npos) << e.what();
}

TEST(Bvh, NonNumbersAndNaN) {
  for (const char* bad : {"abc", "nan", "inf", "1.2.3", "--1"}) {
    std::string t = kBvh;
    t.replace(t.rfind("90 0 0"), 2, bad);
    Error e = expect_error([&] { parse_bvh(t, "t.bvh"); });
    EXPECT_EQ(e.line(), 25) << bad;
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  std::string t = kBvh;
  t.replace(t.find("OFFSET 10 0 0"), 13, "OFFSET 10 nan 0");
  Error e = expect_error([&] { parse_bvh(t, "t.bvh"); });
  EXPECT_EQ(e.line(), 12);
  t = kBvh;
  t.replace(t.find("OFFSET 10 0 0"), 13, "OFFSET 10 x 0");
  e = expect_error([&] { parse_bvh(t, "t.bvh"); });
  EXPECT_EQ(e.line(), 12);
}

TEST(Bvh, TruncatedAnywhereIsAnError) {
  const std::string full = kBvh;
  // Every cut inside the header and inside the frame lines (cuts at the end
  // of a frame line shorten that frame: an error too).
  int checked = 0;
  for (size_t cut = 0; cut + 2 < full.size(); cut += 3) {
    const std::string t = full.substr(0, cut);
    try {
      parse_bvh(t, "t.bvh", cm());
      ADD_FAILURE() << "no error for a cut at " << cut;
    } catch (const Error& e) {
      EXPECT_TRUE(e.line().has_value()) << e.what();
      EXPECT_GE(*e.line(), 1);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
  // Frames: larger than the data lines.
  std::string t = full;
  t.replace(t.find("Frames: 2"), 9, "Frames: 3");
  Error e = expect_error([&] { parse_bvh(t, "t.bvh"); });
  EXPECT_NE(std::string(e.what()).find("2 of 3 frames"), std::string::npos) << e.what();
  t = full;
  t.replace(t.find("Frames: 2"), 9, "Frames: 1");
  e = expect_error([&] { parse_bvh(t, "t.bvh"); });
  EXPECT_EQ(e.line(), 25);
}

TEST(Bvh, StructuralErrors) {
  auto check = [](std::string from, std::string to, int line, const char* needle) {
    std::string t = kBvh;
    t.replace(t.find(from), from.size(), to);
    Error e = expect_error([&] { parse_bvh(t, "t.bvh"); });
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  };
  check("CHANNELS 3 Xrotation", "CHANNELS 3 Wrotation", 9, "channel name");
  check("CHANNELS 3 Yrotation", "CHANNELS 7 Yrotation", 13, "0..6");
  check("Zrotation Yrotation\n    JOINT", "Zrotation Zrotation\n    JOINT", 9, "repeated");
  check("HIERARCHY", "HIERARCHX", 1, "HIERARCHY");
  check("MOTION", "MOTON", 21, "MOTION");
  check("Frame Time: 0.0333333", "Frame Time: 0", 23, "Frame Time");
  check("Frames: 2", "Frames: -2", 22, "frame count");
}

TEST(Bvh, AutoScaleRule) {
  std::string reason;
  EXPECT_DOUBLE_EQ(bvh_auto_scale(2.0, &reason), 1.0);
  EXPECT_NE(reason.find("auto"), std::string::npos);
  EXPECT_DOUBLE_EQ(bvh_auto_scale(36.0), 0.0254 / 0.45);
  EXPECT_DOUBLE_EQ(bvh_auto_scale(80.0), 0.0254);
  EXPECT_DOUBLE_EQ(bvh_auto_scale(200.0), 0.01);
  EXPECT_DOUBLE_EQ(bvh_auto_scale(2000.0), 0.001);
  EXPECT_DOUBLE_EQ(bvh_auto_scale(0.0), 1.0);
}

TEST(Bvh, WriterFormat) {
  const MotionFile mf = parse_bvh(kBvh, "t.bvh", cm());
  const std::string out = format_bvh(mf.skeleton, mf.motion);
  EXPECT_EQ(out.rfind("HIERARCHY\nROOT Hips\n{\n\tOFFSET ", 0), 0u) << out.substr(0, 80);
  EXPECT_NE(out.find("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"), std::string::npos);
  EXPECT_NE(out.find("\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"), std::string::npos);
  EXPECT_NE(out.find("End Site"), std::string::npos);
  EXPECT_NE(out.find("Frames: 2\nFrame Time: 0.0333333333333\n"), std::string::npos);
  // Written in cm, Y up: the root position line starts with 1 2 3.
  EXPECT_NE(out.find("\n1.000000000 2.000000000 3.000000000 "), std::string::npos);
}

// ---------------------------------------------------------------- real data

double rest_height(const Skeleton& s) {
  const auto p = s.rest_positions();
  double lo = 1e9, hi = -1e9;
  for (int j = 0; j < s.size(); ++j) {
    const Vec3 q = s.has_end_site(j) ? Vec3(p[j] + s.end_site(j)) : p[j];
    lo = std::min({lo, p[j].z(), q.z()});
    hi = std::max({hi, p[j].z(), q.z()});
  }
  return hi - lo;
}

TEST(BvhData, ReadsEveryBvhWithTheRightScale) {
  OMC_REQUIRE_DATA();
  struct Folder {
    const char* dir;
    double scale;
    int joints;
  };
  const Folder folders[] = {{"motions/cmu", 0.0254 / 0.45, 31},
                            {"motions/cmu-daz", 0.01, 43},
                            {"motions/bandai", 0.01, 21}};  // 22 minus the folded static root
  const auto t0 = std::chrono::steady_clock::now();
  std::uintmax_t bytes = 0;
  for (const Folder& f : folders) {
    int count = 0;
    double span_lo = 1e9, span_hi = 0;
    for (const auto& e : std::filesystem::directory_iterator(test::data_path(f.dir))) {
      if (e.path().extension() != ".bvh") continue;
      SCOPED_TRACE(e.path().string());
      bytes += e.file_size();
      const MotionFile mf = read_motion(e.path());
      ++count;
      span_lo = std::min(span_lo, skeleton_span(mf.skeleton));
      span_hi = std::max(span_hi, skeleton_span(mf.skeleton));
      EXPECT_DOUBLE_EQ(mf.scale_m_per_unit, f.scale) << mf.scale_reason;
      EXPECT_EQ(mf.skeleton.size(), f.joints);
      EXPECT_GT(mf.motion.frames, 0);
      for (const Vec3& r : mf.motion.root_positions) ASSERT_TRUE(r.allFinite());
      for (const Quat& q : mf.motion.local_rotations) ASSERT_TRUE(q.coeffs().allFinite());
      if (std::string(f.dir) == "motions/bandai") {
        EXPECT_DOUBLE_EQ(mf.motion.fps, 30.0);
        EXPECT_EQ(mf.notes.size(), 1u);  // the dropped joint_Root
        EXPECT_EQ(mf.skeleton.name(0), "Hips");
        // Bandai's rest pose is not a T-pose (and some takes start crouched):
        // check the span the scale rule uses.
        const double span = skeleton_span(mf.skeleton);
        EXPECT_GT(span, 1.2);
        EXPECT_LT(span, 2.6);
      } else {
        EXPECT_DOUBLE_EQ(mf.motion.fps, 120.0);
        EXPECT_EQ(mf.skeleton.name(0), "Hips");
        EXPECT_TRUE(mf.skeleton.find("LeftUpLeg").has_value());
        const double h = rest_height(mf.skeleton);
        EXPECT_GT(h, 1.2);
        EXPECT_LT(h, 2.2);
        EXPECT_EQ(mf.reference_frames, std::string(f.dir) == "motions/cmu-daz" ? 1 : 0);
      }
    }
    EXPECT_GT(count, 0) << f.dir;
    std::printf("%s: %d files, span %.3f..%.3f m\n", f.dir, count, span_lo, span_hi);
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("read %.1f MB of BVH in %.2f s\n", bytes / 1e6, s);
}

void expect_round_trip(const std::filesystem::path& file) {
  const MotionFile a = read_bvh(file);
  const auto dir = test::temp_dir("bvh_round_trip");
  const auto out = dir / "out.bvh";
  write_bvh(out, a.skeleton, a.motion);
  const MotionFile b = read_bvh(out);
  EXPECT_DOUBLE_EQ(b.scale_m_per_unit, 0.01) << b.scale_reason;  // written in cm
  ASSERT_EQ(b.skeleton.size(), a.skeleton.size());
  ASSERT_EQ(b.motion.frames, a.motion.frames);
  EXPECT_NEAR(b.motion.fps, a.motion.fps, 1e-9);
  EXPECT_EQ(b.original_names, a.skeleton.names());
  double worst = 0;
  Pose pa, pb;
  for (int f = 0; f < a.motion.frames; ++f) {
    forward_kinematics(a.skeleton, a.motion, f, pa);
    forward_kinematics(b.skeleton, b.motion, f, pb);
    for (int j = 0; j < a.skeleton.size(); ++j) worst = std::max(worst, (pa.positions[j] - pb.positions[j]).norm());
  }
  std::printf("%s: round trip max %.3g m over %d frames\n", file.filename().string().c_str(), worst, a.motion.frames);
  EXPECT_LT(worst, 1e-6);
}

TEST(BvhData, RoundTripCmu131_03) {
  OMC_REQUIRE_DATA();
  expect_round_trip(test::data_path("motions/cmu/131_03.bvh"));
}

TEST(BvhData, RoundTripDaz) {
  OMC_REQUIRE_DATA();
  expect_round_trip(test::data_path("motions/cmu-daz/02_01.bvh"));
}

}  // namespace
}  // namespace omc
