#include "openmocap/markers/marker_layout.hpp"

#include <gtest/gtest.h>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/skeleton/joint_names.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

const char* kCmu41 =
    "LFHD RFHD LBHD RBHD C7 T10 CLAV STRN RBAC LSHO LUPA LELB LFRM LWRA LWRB LFIN RSHO RUPA RELB RFRM RWRA RWRB "
    "RFIN LFWT RFWT LBWT RBWT LTHI LKNE LSHN LANK LHEE LTOE LMT5 RTHI RKNE RSHN RANK RHEE RTOE RMT5";
const char* kSfu53 =
    "ARIEL LFHD LBHD RFHD RBHD C7 T10 CLAV STRN LFSH LBSH LUPA LELB LIEL LOWR LIWR LWRE LIHAND LOHAND RFSH RBSH "
    "RUPA RELB RIEL ROWR RIWR RWRE RIHAND ROHAND LFWT LMWT LBWT RFWT RMWT RBWT LHIP LKNE LKNI LSHN LANK LHEL LMT5 "
    "LMT1 LTOE RHIP RKNE RKNI RSHN RANK RHEL RMT5 RMT1 RTOE";

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

TEST(MarkerLayout, Cmu41NamesAndReferences) {
  auto l = MarkerLayout::builtin("cmu41");
  EXPECT_EQ(l.size(), 41);
  EXPECT_EQ(joined(l.names()), kCmu41);
  std::vector<std::string> refs;
  for (int i : l.reference_indices()) refs.push_back(l.marker(i).name);
  EXPECT_EQ(joined(refs), "LFWT RFWT LBWT RBWT STRN T10");
}

TEST(MarkerLayout, Sfu53MatchesFileOrder) {
  auto l = MarkerLayout::builtin("sfu53");
  EXPECT_EQ(joined(l.names()), kSfu53);
  EXPECT_EQ(l.reference_indices().size(), 8u);
  if (test::have_data()) {
    // The layout order is the SFU export order listed in MARKERS53.tsv.
    auto lines = split_lines(read_file(test::data_path("markers/real/sfu/MARKERS53.tsv")));
    ASSERT_EQ(lines.size(), 54u);
    for (int i = 0; i < 53; ++i) {
      auto line = std::string(lines[i + 1]);
      auto a = line.find('\t'), b = line.find('\t', a + 1);
      EXPECT_EQ(line.substr(a + 1, b - a - 1), l.marker(i).name);
    }
  }
}

TEST(MarkerLayout, MirrorsAreSymmetric) {
  for (const char* name : {"cmu41", "sfu53"}) {
    auto l = MarkerLayout::builtin(name);
    const auto& joints = canonical_cmu_joints();
    for (int i = 0; i < l.size(); ++i) {
      const auto& m = l.marker(i);
      int k = l.mirror_index(i);
      const auto& o = l.marker(k);
      EXPECT_EQ(l.mirror_index(k), i) << m.name;
      if (k == i) {
        continue;  // midline marker
      }
      EXPECT_NEAR(m.landmark.shift.x(), -o.landmark.shift.x(), 1e-12) << m.name;
      EXPECT_NEAR(m.landmark.dir.x(), -o.landmark.dir.x(), 1e-12) << m.name;
      EXPECT_EQ(m.landmark.at, mirror_joint_name(o.landmark.at)) << m.name;
      // A left marker rides on left or midline joints, never on the right side.
      const std::string wrong = m.name[0] == 'L' ? "Right" : "Left";
      EXPECT_NE(m.landmark.at.rfind(wrong, 0), 0u) << m.name;
      for (auto& s : m.segments) EXPECT_NE(s.rfind(wrong, 0), 0u) << m.name << " on " << s;
      for (auto& s : m.segments) EXPECT_NE(std::find(joints.begin(), joints.end(), s), joints.end()) << s;
      EXPECT_NE(std::find(joints.begin(), joints.end(), m.landmark.at), joints.end()) << m.landmark.at;
    }
  }
}

TEST(MarkerLayout, MirrorJointNames) {
  EXPECT_EQ(mirror_joint_name("LeftForeArm"), "RightForeArm");
  EXPECT_EQ(mirror_joint_name("RightToeBase"), "LeftToeBase");
  EXPECT_EQ(mirror_joint_name("LHipJoint"), "RHipJoint");
  EXPECT_EQ(mirror_joint_name("Spine1"), "Spine1");
}

TEST(MarkerLayout, BadFilesGiveClearErrors) {
  auto dir = test::temp_dir("layout");
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    write_file_atomic(dir / "l.json", text);
    try {
      MarkerLayout::load(dir / "l.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("l.json"), std::string::npos) << e.what();
    }
  };
  expect_error("{\"name\": \"x\", \"markers\": [", "malformed JSON");
  expect_error("{\"name\": \"x\"}", "markers");
  expect_error(R"({"name":"x","markers":[{"name":"A","at":"Head","dir":[0,0,0],"segments":["Head"]}],"reference_markers":[]})",
               "non-zero");
  expect_error(R"({"name":"x","markers":[{"name":"B","mirror":"Q"}],"reference_markers":[]})", "unknown marker 'Q'");
  expect_error(R"({"name":"x","markers":[{"name":"A","at":"Head","dir":[0,0,1],"segments":["Head"]}],"reference_markers":["Z"]})",
               "reference marker 'Z'");
  EXPECT_THROW(MarkerLayout::builtin("nope"), Error);
}

}  // namespace
}  // namespace omc
