// ASF/AMC reader tests: small inline files for the conversion rules and the
// errors, and the real CMU files (BVH against AMC, rest pose, every take).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/asf_amc.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

// Two-bone arm along +X (ASF, Y up): root -> upper (length 2, axis 0 0 90
// XYZ, dof rx ry rz) -> lower (length 1, dof rz).
const char* kAsf = R"(# test
:version 1.10
:name VICON
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
   free text: with colons
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name upper
     direction 1 0 0
     length 2
     axis 0 0 90  XYZ
    dof rx ry rz
    limits (-10.0 10.0)
           (-10.0 10.0)
           (-10.0 10.0)
  end
  begin
     id 2
     name lower
     direction 1 0 0
     length 1
     axis 0 0 0   XYZ
    dof rz
    limits (-10.0 10.0)
  end
:hierarchy
  begin
    root upper
    upper lower
  end
)";

const char* kAmc = R"(#!OML:ASF test.ASF
:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
upper 0 0 0
lower 0
2
root 1 2 3 0 90 0
upper 0 0 0
lower 90
)";

const double kUnit = 0.0254 / 0.45;

AsfSkeleton tiny() { return parse_asf(kAsf, "tiny.asf"); }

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

TEST(AsfAmc, ParsesUnitsBonesAndHierarchy) {
  const AsfSkeleton a = tiny();
  EXPECT_EQ(a.name, "VICON");
  EXPECT_DOUBLE_EQ(a.length_unit, 0.45);
  EXPECT_TRUE(a.degrees);
  ASSERT_EQ(a.bones.size(), 3u);
  EXPECT_EQ(a.bones[0].name, "root");
  EXPECT_EQ(a.bones[0].dofs.size(), 6u);
  EXPECT_EQ(a.bones[1].dofs, (std::vector<AsfDof>{AsfDof::RX, AsfDof::RY, AsfDof::RZ}));
  ASSERT_EQ(a.bones[1].limits.size(), 3u);
  EXPECT_NEAR(a.bones[1].limits[0].first, deg2rad(-10.0), 1e-12);
  EXPECT_NEAR(a.scale_m_per_unit, kUnit, 1e-15);
  ASSERT_EQ(a.skeleton.size(), 3);
  EXPECT_EQ(a.original_names, (std::vector<std::string>{"root", "upper", "lower"}));
  // BVH model: children of the root at offset 0, then parent direction * length.
  EXPECT_NEAR(a.skeleton.offset(1).norm(), 0.0, 1e-15);
  EXPECT_TRUE(a.skeleton.offset(2).isApprox(Vec3(2 * kUnit, 0, 0), 1e-12));
  ASSERT_TRUE(a.skeleton.has_end_site(2));
  EXPECT_TRUE(a.skeleton.end_site(2).isApprox(Vec3(kUnit, 0, 0), 1e-12));
}

TEST(AsfAmc, RotationIsAxisConjugatedAndZUp) {
  const AsfSkeleton a = tiny();
  const Motion m = parse_amc(kAmc, "tiny.amc", a);
  ASSERT_EQ(m.frames, 2);
  EXPECT_DOUBLE_EQ(m.fps, 120.0);
  // Y up (1, 2, 3) -> Z up (1, -3, 2), ASF units -> metres.
  EXPECT_TRUE(m.root_positions[0].isApprox(Vec3(1, -3, 2) * kUnit, 1e-12));
  // Frame 2: root RY 90 (about ASF +Y = world +Z), lower rz 90 about its
  // axis frame (identity: ASF Z = world -Y).
  const Pose p = forward_kinematics(a.skeleton, m, 1);
  const Vec3 root = m.root_positions[1];
  // Upper bone along ASF +X rotated 90 deg about +Y -> ASF -Z -> world +Y.
  EXPECT_TRUE((p.positions[2] - root).isApprox(Vec3(0, 2 * kUnit, 0), 1e-9)) << (p.positions[2] - root).transpose();
  // Lower: ASF rz 90 turns +X to +Y (ASF, up) -> world +Z, then the root's
  // turn leaves Z alone.
  const Vec3 tip = p.positions[2] + p.rotations[2] * a.skeleton.end_site(2);
  EXPECT_TRUE((tip - p.positions[2]).isApprox(Vec3(0, 0, kUnit), 1e-9)) << (tip - p.positions[2]).transpose();
}

TEST(AsfAmc, BoneAxisChangesTheRotationAxis) {
  // upper has axis 0 0 90: its local x is ASF +Y. AMC rx 90 then rotates
  // about ASF +Y, turning the bone (+X) to -Z (ASF) = world +Y.
  const AsfSkeleton a = tiny();
  const std::string amc = "1\nroot 0 0 0 0 0 0\nupper 90 0 0\nlower 0\n";
  const Motion m = parse_amc(amc, "t.amc", a);
  const Pose p = forward_kinematics(a.skeleton, m, 0);
  EXPECT_TRUE((p.positions[2] - p.positions[1]).isApprox(Vec3(0, 2 * kUnit, 0), 1e-9))
      << (p.positions[2] - p.positions[1]).transpose();
}

TEST(AsfAmc, ValuesAreNeverClampedToLimits) {
  const AsfSkeleton a = tiny();
  const Motion m = parse_amc("1\nroot 0 0 0 0 0 0\nupper 0 0 0\nlower 170\n", "t.amc", a);
  // Limit is +-10 deg; 170 deg must come through.
  EXPECT_NEAR(rad2deg(Eigen::AngleAxisd(m.rotation(0, 2)).angle()), 170.0, 1e-9);
}

TEST(AsfAmc, RadiansHeader) {
  const AsfSkeleton a = tiny();
  const Motion m = parse_amc(":RADIANS\n1\nroot 0 0 0 0 0 0\nupper 0 0 0\nlower 1.5\n", "t.amc", a);
  EXPECT_NEAR(Eigen::AngleAxisd(m.rotation(0, 2)).angle(), 1.5, 1e-12);
}

TEST(AsfAmc, MalformedAsf) {
  const std::string asf = kAsf;
  {  // missing :hierarchy
    const std::string t = asf.substr(0, asf.find(":hierarchy"));
    Error e = expect_error([&] { parse_asf(t, "x.asf"); });
    EXPECT_NE(std::string(e.what()).find(":hierarchy"), std::string::npos) << e.what();
    EXPECT_TRUE(e.line().has_value());
  }
  {  // truncated inside a bone, inside limits, inside the hierarchy
    for (const char* cut : {"length 2", "(-10.0 10.0)\n           (-10", "upper lower", "     name lower"}) {
      const std::string t = asf.substr(0, asf.find(cut) + std::string(cut).size());
      Error e = expect_error([&] { parse_asf(t, "x.asf"); });
      EXPECT_TRUE(e.line().has_value()) << cut;
      EXPECT_EQ(e.file(), "x.asf");
    }
  }
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = asf;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  {
    Error e = expect_error([&] { parse_asf(replaced("length 2", "length two"), "x.asf"); });
    EXPECT_EQ(e.line(), 20);
    EXPECT_NE(std::string(e.what()).find("two"), std::string::npos);
  }
  {
    Error e = expect_error([&] { parse_asf(replaced("length 2", "length nan"), "x.asf"); });
    EXPECT_EQ(e.line(), 20);
  }
  {
    Error e = expect_error([&] { parse_asf(replaced("upper lower", "upper elbow"), "x.asf"); });
    EXPECT_NE(std::string(e.what()).find("elbow"), std::string::npos);
  }
  {
    Error e = expect_error([&] { parse_asf(replaced("dof rz", "dof tx"), "x.asf"); });
    EXPECT_NE(std::string(e.what()).find("not supported"), std::string::npos) << e.what();
  }
  {
    Error e = expect_error([&] { parse_asf(replaced("direction 1 0 0\n     length 1", "direction 1 0\n     length 1"), "x.asf"); });
    EXPECT_TRUE(e.line().has_value());
  }
}

TEST(AsfAmc, MalformedAmc) {
  const AsfSkeleton a = tiny();
  const std::string amc = kAmc;
  AmcReadOptions strict;
  strict.drop_incomplete_last_frame = false;
  auto check = [&](const std::string& text, int line, const std::string& needle) {
    Error e = expect_error([&] { parse_amc(text, "x.amc", a, strict); });
    EXPECT_EQ(e.file(), "x.amc");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  };
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = amc;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  check(replaced("upper 0 0 0\nlower 0", "upper 0 0 0\nelbow 0"), 7, "unknown bone 'elbow'");
  check(replaced("upper 0 0 0\nlower 0", "upper 0 0\nlower 0"), 6, "expected 3 values");
  check(replaced("upper 0 0 0\nlower 0", "upper 0 0 0 0\nlower 0"), 6, "found 4");
  check(replaced("upper 0 0 0\nlower 0", "upper 0 x 0\nlower 0"), 6, "'x'");
  check(replaced("upper 0 0 0\nlower 0", "upper 0 nan 0\nlower 0"), 6, "finite");
  check(replaced("upper 0 0 0\nlower 0", "upper 0 0 0\nlower 0\nlower 0"), 8, "twice");
  check(replaced("\n2\n", "\n3\n"), 8, "expected frame number 2");
  // Truncated: mid-line, after a bone of the last frame, after the header.
  check(amc.substr(0, amc.rfind("lower 90") + 5), 11, "expected 1 values");
  check(amc.substr(0, amc.rfind("lower 90")), 8, "no line for bone 'lower'");
  check(amc.substr(0, amc.rfind("root 1 2 3 0 90") + 8), 9, "expected 6 values");
  check(amc.substr(0, amc.find("1\nroot")), 3, "no frames");
  check(replaced("upper 0 0 0\nlower 0", "upper 0 0 0"), 4, "frame 1 has no line for bone 'lower'");
  // By default only an incomplete LAST frame is dropped, with a note.
  std::vector<std::string> notes;
  const Motion m = parse_amc(amc.substr(0, amc.rfind("lower 90")), "x.amc", a, {}, &notes);
  EXPECT_EQ(m.frames, 1);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("incomplete last frame 2"), std::string::npos) << notes[0];
  Error e = expect_error([&] { parse_amc(replaced("upper 0 0 0\nlower 0", "upper 0 0 0"), "x.amc", a); });
  EXPECT_EQ(e.line(), 4);
}

TEST(AsfAmc, RestMotionIsIdentity) {
  const AsfSkeleton a = tiny();
  const Motion m = asf_rest_motion(a);
  ASSERT_EQ(m.frames, 1);
  for (const Quat& q : m.local_rotations) EXPECT_NEAR(q.angularDistance(Quat::Identity()), 0, 1e-15);
}

// ---------------------------------------------------------------- real data

double degrees_between(const Vec3& a, const Vec3& b) {
  return rad2deg(std::atan2(a.cross(b).norm(), a.dot(b)));
}

// The issue's acceptance test: cmu/131_03.bvh against 131.asf + 131_03.amc.
TEST(AsfAmcBvh, Cmu131_03AgreesWithBvh) {
  OMC_REQUIRE_DATA();
  const MotionFile bvh = read_bvh(test::data_path("motions/cmu/131_03.bvh"));
  const MotionFile amc = read_motion(test::data_path("motions/cmu-asfamc/131_03.amc"));
  EXPECT_NEAR(bvh.scale_m_per_unit, kUnit, 1e-12) << bvh.scale_reason;
  ASSERT_EQ(bvh.motion.frames, 1102);
  ASSERT_EQ(amc.motion.frames, 1102);
  const Skeleton& sb = bvh.skeleton;
  const Skeleton& sa = amc.skeleton;
  const std::vector<std::string> lower = {"Hips",        "LHipJoint",  "LeftUpLeg",  "LeftLeg",  "LeftFoot",
                                          "LeftToeBase", "RHipJoint",  "RightUpLeg", "RightLeg", "RightFoot",
                                          "RightToeBase", "LowerBack", "Spine",      "Spine1"};
  // Upper body: shifted by the thorax segment that this BVH release drops.
  const std::vector<std::string> upper = {"Neck",     "Neck1",        "Head",         "LeftShoulder", "LeftArm",
                                          "LeftForeArm", "LeftHand", "RightShoulder", "RightArm",     "RightForeArm",
                                          "RightHand"};
  // Bones (parent, child) whose world directions must agree.
  const std::vector<std::pair<std::string, std::string>> bones = {
      {"Neck1", "Head"},       {"LeftArm", "LeftForeArm"},   {"LeftForeArm", "LeftHand"},
      {"RightArm", "RightForeArm"}, {"RightForeArm", "RightHand"}, {"LeftShoulder", "LeftArm"},
      {"RightShoulder", "RightArm"}, {"Neck", "Neck1"},       {"LeftUpLeg", "LeftLeg"},
      {"LeftLeg", "LeftFoot"}};
  const int thorax = sa.index_of("Spine1");
  const int neck = sa.index_of("Neck");
  const Vec3 thorax_rest = sa.offset(neck);  // thorax direction * length, metres
  EXPECT_NEAR(thorax_rest.norm(), 1.98337 * kUnit, 1e-6);
  EXPECT_NEAR(thorax_rest.norm(), 0.11195, 5e-6);
  double max_lower = 0, max_upper_shift = 0, max_upper_len = 0, max_dir = 0;
  std::map<std::string, double> per_joint;
  Pose pb, pa;
  for (int f = 0; f < 1102; ++f) {
    forward_kinematics(sb, bvh.motion, f, pb);
    forward_kinematics(sa, amc.motion, f, pa);
    for (const auto& n : lower) {
      const double d = (pb.positions[sb.index_of(n)] - pa.positions[sa.index_of(n)]).norm();
      per_joint[n] = std::max(per_joint[n], d);
      max_lower = std::max(max_lower, d);
    }
    const Vec3 shift = pa.rotations[thorax] * thorax_rest;  // AMC - BVH expected
    for (const auto& n : upper) {
      const Vec3 d = pa.positions[sa.index_of(n)] - pb.positions[sb.index_of(n)];
      max_upper_shift = std::max(max_upper_shift, (d - shift).norm());
      max_upper_len = std::max(max_upper_len, std::abs(d.norm() - thorax_rest.norm()));
    }
    for (const auto& [p, c] : bones) {
      const Vec3 db = pb.positions[sb.index_of(c)] - pb.positions[sb.index_of(p)];
      const Vec3 da = pa.positions[sa.index_of(c)] - pa.positions[sa.index_of(p)];
      max_dir = std::max(max_dir, degrees_between(db, da));
    }
  }
  for (const auto& [n, d] : per_joint) RecordProperty(n, std::to_string(d * 1000) + " mm");
  std::printf("131_03 BVH vs AMC: lower body max %.4f mm; upper body minus thorax shift max %.4f mm; "
              "|shift| - thorax max %.4f mm; bone directions max %.4f deg\n",
              max_lower * 1000, max_upper_shift * 1000, max_upper_len * 1000, max_dir);
  EXPECT_LT(max_lower, 1e-3);
  EXPECT_LT(max_upper_shift, 1e-3);
  EXPECT_LT(max_upper_len, 1e-3);
  EXPECT_LT(max_dir, 0.1);
}

TEST(AsfAmcBvh, RestPoseOf01IsATPose) {
  OMC_REQUIRE_DATA();
  const AsfSkeleton a = read_asf(test::data_path("motions/cmu-asfamc/01.asf"));
  const Skeleton& s = a.skeleton;
  const std::vector<Vec3> p = s.rest_positions();
  auto dir = [&](const char* from, const char* to) { return (p[s.index_of(to)] - p[s.index_of(from)]).normalized(); };
  const double left_arm = degrees_between(dir("LeftArm", "LeftForeArm"), Vec3::UnitX());
  const double right_arm = degrees_between(dir("RightArm", "RightForeArm"), -Vec3::UnitX());
  const double left_fore = degrees_between(dir("LeftForeArm", "LeftHand"), Vec3::UnitX());
  const double left_thigh = degrees_between(dir("LeftUpLeg", "LeftLeg"), -Vec3::UnitZ());
  const double left_shin = degrees_between(dir("LeftLeg", "LeftFoot"), -Vec3::UnitZ());
  const double spine = degrees_between(dir("LowerBack", "Neck"), Vec3::UnitZ());
  const Vec3 foot = p[s.index_of("LeftFoot")], toe = p[s.index_of("LeftToeBase")];
  const Vec3 toe_dir = (toe - foot).normalized();
  double zmin = 0, zmax = 0;
  for (int j = 0; j < s.size(); ++j) {
    zmin = std::min(zmin, p[j].z());
    zmax = std::max(zmax, p[j].z());
    if (s.has_end_site(j)) {
      zmin = std::min(zmin, (p[j] + s.end_site(j)).z());
      zmax = std::max(zmax, (p[j] + s.end_site(j)).z());
    }
  }
  std::printf("01.asf rest: upper arm %.2f/%.2f deg from +-X, forearm %.2f, thigh %.2f, shin %.2f deg from -Z, "
              "spine %.2f deg from +Z, foot->toe (%.3f %.3f %.3f), hip height %.3f m, height %.3f m\n",
              left_arm, right_arm, left_fore, left_thigh, left_shin, spine, toe_dir.x(), toe_dir.y(), toe_dir.z(),
              -zmin, zmax - zmin);
  // Measured: arms exactly horizontal along +-X (a T-pose); thighs and
  // shins 20 deg off vertical (ASF direction (+-0.342, -0.940, 0): the legs
  // spread sideways in the X-Z plane, knees straight); spine 2.1 deg off
  // vertical; the foot points forward (-Y, the CMU facing direction after
  // the Y-up -> Z-up turn) and slightly down.
  EXPECT_LT(left_arm, 0.01);
  EXPECT_LT(right_arm, 0.01);
  EXPECT_LT(left_fore, 0.01);
  EXPECT_NEAR(left_thigh, 20.0, 0.01);
  EXPECT_NEAR(left_shin, 20.0, 0.01);
  EXPECT_NEAR(degrees_between(dir("LeftUpLeg", "LeftLeg"), Vec3(0.34202, 0, -0.939693)), 0.0, 0.01);
  EXPECT_NEAR(spine, 2.11, 0.05);
  EXPECT_LT(toe_dir.y(), -0.95);
  EXPECT_LT(toe_dir.z(), 0.0);
  EXPECT_NEAR(-zmin, 0.919, 0.002);         // root above the lowest point
  EXPECT_NEAR(zmax - zmin, 1.564, 0.002);   // head end to toe end
}

TEST(AsfAmcBvh, ReadsEveryAsfAmc) {
  OMC_REQUIRE_DATA();
  const auto dir = test::data_path("motions/cmu-asfamc");
  int asf = 0, amc = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const auto ext = e.path().extension();
    if (ext != ".asf" && ext != ".amc") continue;
    SCOPED_TRACE(e.path().string());
    const MotionFile mf = read_motion(e.path());
    if (ext == ".asf") {
      ++asf;
      EXPECT_EQ(mf.format, "asf");
      EXPECT_EQ(mf.motion.frames, 0);
      EXPECT_EQ(mf.skeleton.size(), 31);
      const auto p = mf.skeleton.rest_positions();
      double zmin = 1e9, zmax = -1e9;
      for (int j = 0; j < mf.skeleton.size(); ++j) {
        Vec3 q = mf.skeleton.has_end_site(j) ? Vec3(p[j] + mf.skeleton.end_site(j)) : p[j];
        zmin = std::min({zmin, p[j].z(), q.z()});
        zmax = std::max({zmax, p[j].z(), q.z()});
      }
      EXPECT_GT(zmax - zmin, 1.2);
      EXPECT_LT(zmax - zmin, 2.2);
      EXPECT_TRUE(mf.skeleton.find("LeftUpLeg").has_value());
      continue;
    }
    ++amc;
    EXPECT_EQ(mf.format, "asf/amc");
    EXPECT_GT(mf.motion.frames, 0);
    if (e.path().filename() == "golf_01.amc") {
      // The shared copy is cut short in its last frame (444): dropped with a note.
      EXPECT_EQ(mf.motion.frames, 443);
      EXPECT_EQ(mf.notes.size(), 1u);
    } else {
      EXPECT_TRUE(mf.notes.empty()) << mf.notes[0];
    }
    for (const Vec3& r : mf.motion.root_positions) ASSERT_TRUE(r.allFinite());
    for (const Quat& q : mf.motion.local_rotations) ASSERT_TRUE(q.coeffs().allFinite());
  }
  EXPECT_EQ(asf, 12);
  EXPECT_EQ(amc, 33);
}

TEST(MotionFile, FindsTheSkeletonByLongestPrefix) {
  OMC_REQUIRE_DATA();
  const auto tmp = test::temp_dir("motion_file");
  const std::string asf = read_file(test::data_path("motions/cmu-asfamc/01.asf"));
  const std::string amc = "1\nroot 0 0 0 0 0 0\n" ;
  write_file_atomic(tmp / "golf.asf", asf);
  write_file_atomic(tmp / "golf_01.amc", read_file(test::data_path("motions/cmu-asfamc/01_01.amc")));
  const MotionFile g = read_motion(tmp / "golf_01.amc");
  EXPECT_EQ(g.motion.frames, 2751);
  EXPECT_EQ(g.original_names[0], "root");
  EXPECT_EQ(g.skeleton.name(0), "Hips");
  Error e = expect_error([&] { read_motion(tmp / "nothing_01.amc"); });
  EXPECT_NE(std::string(e.what()).find("no skeleton"), std::string::npos);
  Error e2 = expect_error([&] { read_motion(tmp / "golf.fbx"); });
  EXPECT_NE(std::string(e2.what()).find("extension"), std::string::npos);
  (void)amc;
  for (const char* take : {"charleston1.amc", "zombie.amc", "131_03.amc"}) {
    const MotionFile m = read_motion(test::data_path(std::string("motions/cmu-asfamc/") + take));
    EXPECT_GT(m.motion.frames, 0) << take;
  }
}

}  // namespace
}  // namespace omc
