#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <zlib.h>

#include "body_test_util.hpp"
#include "openmocap/body/makehuman.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/skeleton/joint_names.hpp"
#include "test_data.hpp"

using namespace omc;
using omc::test::joint;
namespace fs = std::filesystem;

namespace {
fs::path mh_dir() { return omc::test::data_path("body/makehuman"); }

const MakeHumanModel& model() {
  static std::unique_ptr<MakeHumanModel> m = [] {
    auto t0 = std::chrono::steady_clock::now();
    auto p = std::make_unique<MakeHumanModel>(mh_dir());
    auto t1 = std::chrono::steady_clock::now();
    std::printf("MakeHuman assets loaded in %.0f ms\n", std::chrono::duration<double, std::milli>(t1 - t0).count());
    return p;
  }();
  return *m;
}

void expect_error_mentions(const std::function<void()>& f, const std::string& what, std::optional<int> line = {}) {
  try {
    f();
    FAIL() << "no error, expected one mentioning " << what;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    if (line) {
      ASSERT_TRUE(e.line().has_value()) << e.what();
      EXPECT_EQ(*e.line(), *line) << e.what();
    }
  }
}
}  // namespace

TEST(MakeHumanWeights, BlendingFollowsMakeHuman) {
  auto w = macro_target_weights({});
  // default human: 1/6 x each race-gender-young target, plus the two empty
  // universal-*-young-averagemuscle-averageweight files (weight 1/2 each)
  ASSERT_EQ(w.size(), 8u);
  int race = 0;
  for (auto& t : w) {
    const bool universal = t.path.find("universal") != std::string::npos;
    race += !universal;
    EXPECT_NEAR(t.weight, universal ? 0.5 : 1.0 / 6, 1e-12) << t.path;
  }
  EXPECT_EQ(race, 6);
  BodyShape s;
  s.gender = 1;
  s.age = 0.75;
  s.weight = 0.75;
  s.height = 1;
  s.proportions = 0.25;
  double sum_universal = 0, h = 0, p = 0;
  for (auto& t : macro_target_weights(s)) {
    EXPECT_EQ(t.path.find("female"), std::string::npos) << t.path;
    if (t.path.find("universal-") != std::string::npos) sum_universal += t.weight;
    if (t.path.find("maxheight") != std::string::npos) h += t.weight;
    if (t.path.find("uncommonproportions") != std::string::npos) p += t.weight;
    if (t.path == "targets/macrodetails/universal-male-old-averagemuscle-maxweight.target.gz") {
      EXPECT_NEAR(t.weight, 0.5 * 0.5, 1e-12);
    }
  }
  EXPECT_NEAR(sum_universal, 1.0, 1e-12);
  EXPECT_NEAR(h, 1.0, 1e-12);
  EXPECT_NEAR(p, 0.5, 1e-12);
  BodyShape f;
  f.gender = 0;
  f.cupsize = 1;
  int breast = 0;
  for (auto& t : macro_target_weights(f)) breast += t.path.rfind("targets/breast/female-young-averagemuscle-averageweight-maxcup-averagefirmness", 0) == 0;
  EXPECT_EQ(breast, 1);
  BodyShape baby;
  baby.age = 0.1;
  EXPECT_THROW(macro_target_weights(baby), Error);
}

TEST(MakeHumanTarget, ParseErrorsNameTheLine) {
  auto t = parse_target("# c\n\n1 0.5 -0.25 1e-3\r\n  7 0 0 0\n", "t.target", 10);
  ASSERT_EQ(t.indices.size(), 2u);
  EXPECT_EQ(t.indices[1], 7);
  EXPECT_FLOAT_EQ(t.offsets[0].y(), -0.25f);
  expect_error_mentions([] { parse_target("# c\n1 0 0 0\n2 0 0\n", "t.target", 10); }, "t.target", 3);
  expect_error_mentions([] { parse_target("1 0 0 0\nx 0 0 0\n", "t.target", 10); }, "t.target", 2);
  expect_error_mentions([] { parse_target("1 0 0 0 9\n", "t.target", 10); }, "t.target", 1);
  expect_error_mentions([] { parse_target("10 0 0 0\n", "t.target", 10); }, "out of range", 1);
}

TEST(MakeHumanBody, DefaultHuman) {
  OMC_REQUIRE_DATA();
  auto t0 = std::chrono::steady_clock::now();
  auto b = model().build();
  auto t1 = std::chrono::steady_clock::now();
  std::printf("default shape built in %.0f ms\n", std::chrono::duration<double, std::milli>(t1 - t0).count());
  EXPECT_EQ(b->kind, BodyKind::MakeHuman);
  EXPECT_EQ(b->vertex_count(), 13380);
  EXPECT_EQ(b->triangle_count(), 2 * 13378);
  EXPECT_EQ(b->skeleton.names(), canonical_cmu_joints());
  EXPECT_NEAR(test::min_z(b->rest_vertices), 0.f, 1e-6f);
  test::expect_valid_weights(*b);
  test::expect_tpose(*b, 3.0);
  test::expect_symmetric(*b, 0.01);
  const auto& J = b->rest_joints;
  const double arm = test::angle_deg(J[joint(*b, "LeftHand")] - J[joint(*b, "LeftArm")], Vec3(1, 0, 0));
  const double fingers = test::angle_deg(b->rest_tails[joint(*b, "LeftHandFinger1")] - J[joint(*b, "LeftArm")], Vec3(1, 0, 0));
  std::printf("default: height %.3f m, LeftArm->LeftHand %.2f deg from +X, arm->finger tip %.2f deg\n", b->height(),
              arm, fingers);
  EXPECT_NEAR(b->height(), 1.66, 0.06);  // README: 16.59 dm (A-pose; the T-pose straightens the legs' spread)
  // Skeleton offsets reproduce the rest joints.
  auto pose = b->rest_pose();
  for (int j = 0; j < b->joint_count(); ++j) EXPECT_LT((pose.positions[j] - J[j]).norm(), 1e-9);
  // The feet joints sit just above the floor, the head near the top.
  EXPECT_GT(J[joint(*b, "LeftFoot")].z(), 0.03);
  EXPECT_LT(J[joint(*b, "LeftFoot")].z(), 0.15);
  EXPECT_GT(J[joint(*b, "Head")].z(), 1.35);
}

TEST(MakeHumanBody, ShapesMoveJointsAndHeights) {
  OMC_REQUIRE_DATA();
  auto d = model().build();
  struct Case {
    const char* name;
    BodyShape s;
  };
  std::vector<Case> cases;
  auto add = [&](const char* n, auto set) {
    BodyShape s;
    set(s);
    cases.push_back({n, s});
  };
  add("gender 0", [](BodyShape& s) { s.gender = 0; });
  add("gender 1", [](BodyShape& s) { s.gender = 1; });
  add("height 0", [](BodyShape& s) { s.height = 0; });
  add("height 1", [](BodyShape& s) { s.height = 1; });
  add("weight 0", [](BodyShape& s) { s.weight = 0; });
  add("weight 1", [](BodyShape& s) { s.weight = 1; });
  add("female maxcup old", [](BodyShape& s) { s.gender = 0; s.cupsize = 1; s.age = 1; s.muscle = 0.8; });
  std::map<std::string, double> h;
  for (auto& c : cases) {
    auto b = model().build(c.s);
    h[c.name] = b->height();
    std::printf("%-18s height %.3f m, arm %.2f deg\n", c.name, b->height(),
                test::angle_deg(b->rest_joints[joint(*b, "LeftHand")] - b->rest_joints[joint(*b, "LeftArm")], Vec3(1, 0, 0)));
    EXPECT_GT(b->height(), 1.20) << c.name;
    EXPECT_LT(b->height(), 2.40) << c.name;
    EXPECT_NEAR(test::min_z(b->rest_vertices), 0.f, 1e-6f);
    test::expect_tpose(*b, 3.0);
    test::expect_symmetric(*b, 0.01);
    double moved = 0;
    for (int j = 0; j < b->joint_count(); ++j) moved = std::max(moved, (b->rest_joints[j] - d->rest_joints[j]).norm());
    EXPECT_GT(moved, 0.001) << c.name;
    double vmoved = 0;
    for (int i = 0; i < b->vertex_count(); ++i)
      vmoved = std::max<double>(vmoved, (b->rest_vertices[i] - d->rest_vertices[i]).norm());
    EXPECT_GT(vmoved, 0.01) << c.name;
  }
  EXPECT_GT(h["height 1"], h["height 0"] + 0.2);
  EXPECT_GT(h["gender 1"], h["gender 0"] + 0.05);
}

TEST(MakeHumanBody, LbsSpeed) {
  OMC_REQUIRE_DATA();
  auto b = model().build();
  std::vector<Quat> local(b->joint_count(), Quat::Identity());
  local[joint(*b, "LeftForeArm")] = Quat(Eigen::AngleAxisd(1.0, Vec3(0, 0, 1)));
  Pose pose;
  forward_kinematics(b->skeleton, local, b->rest_joints[0], pose);
  SkinWorkspace ws;
  skin(*b, pose, ws);
  const int n = 300;
  auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) skin(*b, pose, ws);
  auto t1 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) skin(*b, pose, ws, true);
  auto t2 = std::chrono::steady_clock::now();
  const double us = std::chrono::duration<double, std::micro>(t1 - t0).count() / n;
  const double usn = std::chrono::duration<double, std::micro>(t2 - t1).count() / n;
  std::printf("MakeHuman LBS: %.1f us/frame positions, %.1f us/frame with normals (%d vertices)\n", us, usn,
              b->vertex_count());
  EXPECT_LT(us, 2000.0);
}

namespace {
fs::path fake_assets(const std::string& tag) {
  auto dir = omc::test::temp_dir(tag);
  fs::create_directories(dir / "mesh");
  fs::create_directories(dir / "rigs/mpfb2");
  fs::create_symlink(mh_dir() / "mesh/base.obj.gz", dir / "mesh/base.obj.gz");
  fs::create_symlink(mh_dir() / "rigs/mpfb2/weights.cmu_mb.json.gz", dir / "rigs/mpfb2/weights.cmu_mb.json.gz");
  fs::copy_file(mh_dir() / "rigs/mpfb2/rig.cmu_mb.json", dir / "rigs/mpfb2/rig.cmu_mb.json");
  fs::create_directories(dir / "targets/macrodetails");
  for (auto& t : macro_target_weights({})) fs::create_symlink(mh_dir() / t.path, dir / t.path);
  return dir;
}
void write(const fs::path& p, const std::string& s) {
  fs::remove(p);
  std::ofstream(p) << s;
}
void write_gz(const fs::path& p, const std::string& s) {
  fs::remove(p);
  gzFile f = gzopen(p.c_str(), "wb");
  gzwrite(f, s.data(), unsigned(s.size()));
  gzclose(f);
}
}  // namespace

TEST(MakeHumanBadInput, MissingAndBrokenFiles) {
  OMC_REQUIRE_DATA();
  expect_error_mentions([] { MakeHumanModel("/nonexistent/mh"); }, "/nonexistent/mh/mesh/base.obj.gz");
  {  // a working copy of the assets builds the default human
    auto dir = fake_assets("mh_ok");
    MakeHumanModel m(dir);
    EXPECT_EQ(m.build()->vertex_count(), 13380);
    // a target the shape needs is missing
    BodyShape s;
    s.weight = 1;
    expect_error_mentions([&] { m.build(s); }, "universal-female-young-averagemuscle-maxweight.target.gz");
    // a garbled target: error with the line
    auto broken = dir / macro_target_weights({})[0].path;
    write_gz(broken, "# header\n12 0.1 0.2 0.3\n13 0.1 zz 0.3\n");
    MakeHumanModel m2(dir);
    expect_error_mentions([&] { m2.build(); }, broken.string(), 3);
  }
  {  // a rig naming an unknown cube
    auto dir = fake_assets("mh_rig");
    auto rig = load_json(dir / "rigs/mpfb2/rig.cmu_mb.json");
    rig["LeftArm"]["head"]["cube_name"] = "joint-l-nonexistent";
    save_json(dir / "rigs/mpfb2/rig.cmu_mb.json", rig);
    expect_error_mentions([&] { MakeHumanModel m(dir); }, "joint-l-nonexistent");
  }
  {  // truncated weights (gzip of half the JSON is not possible here: plain bad file)
    auto dir = fake_assets("mh_w");
    write(dir / "rigs/mpfb2/weights.cmu_mb.json.gz", "{\"weights\": {\"Hips\": [[0, 1.0], [1");
    expect_error_mentions([&] { MakeHumanModel m(dir); }, "weights.cmu_mb.json.gz");
  }
  {  // missing rig
    auto dir = fake_assets("mh_norig");
    fs::remove(dir / "rigs/mpfb2/rig.cmu_mb.json");
    expect_error_mentions([&] { MakeHumanModel m(dir); }, "rig.cmu_mb.json");
    EXPECT_FALSE(makehuman_available(dir));
  }
}

TEST(MakeHumanBody, FactoryChoosesMakeHumanWhenPresent) {
  OMC_REQUIRE_DATA();
  BodyOptions o;
  o.makehuman_dir = mh_dir();
  EXPECT_TRUE(makehuman_available(o.makehuman_dir));
  auto m = make_default_body(o);
  EXPECT_EQ(m->kind(), BodyKind::MakeHuman);
}
