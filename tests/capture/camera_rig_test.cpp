#include "openmocap/capture/camera_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "capture_test_util.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/rotation.hpp"

using namespace omc;

namespace {
bool any_contains(const std::vector<std::string>& v, const std::string& s) {
  for (const auto& x : v)
    if (x.find(s) != std::string::npos) return true;
  return false;
}
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}
}  // namespace

TEST(Camera, LookAtIsARightHandedOpenCvFrame) {
  const Camera c = Camera::look_at("c", Vec3(0, -4, 1), Vec3(0, 0, 1));
  EXPECT_TRUE(c.forward().isApprox(Vec3(0, 1, 0)));
  EXPECT_TRUE(c.orientation.col(0).isApprox(Vec3(1, 0, 0)));  // right
  EXPECT_TRUE(c.orientation.col(1).isApprox(Vec3(0, 0, -1))); // down
  EXPECT_NEAR(c.orientation.determinant(), 1.0, 1e-12);
  EXPECT_THROW(Camera::look_at("c", Vec3(0, 0, 1), Vec3(0, 0, 1)), Error);
  EXPECT_THROW(Camera::look_at("c", Vec3(0, 0, 3), Vec3(0, 0, 1)), Error);  // parallel to up
}

TEST(Camera, SeesOnlyInsideFrustumAndRange) {
  Camera c = Camera::look_at("c", Vec3(0, -5, 1), Vec3(0, 0, 1));
  c.hfov_deg = 60, c.vfov_deg = 40, c.near_m = 0.5, c.far_m = 8;
  const double th = std::tan(deg2rad(30.0)), tv = std::tan(deg2rad(20.0));
  EXPECT_TRUE(c.sees(Vec3(0, 0, 1)));
  EXPECT_TRUE(c.sees(Vec3(0.99 * 5 * th, 0, 1)));
  EXPECT_FALSE(c.sees(Vec3(1.01 * 5 * th, 0, 1)));
  EXPECT_TRUE(c.sees(Vec3(0, 0, 1 + 0.99 * 5 * tv)));
  EXPECT_FALSE(c.sees(Vec3(0, 0, 1 + 1.01 * 5 * tv)));
  EXPECT_FALSE(c.sees(Vec3(0, -10, 1)));     // behind
  EXPECT_FALSE(c.sees(Vec3(0, -4.7, 1)));    // closer than near
  EXPECT_FALSE(c.sees(Vec3(0, 3.1, 1)));     // farther than far
  EXPECT_TRUE(c.sees(Vec3(0, 2.9, 1)));
  // The float view used per frame agrees away from the boundary.
  const CameraRig rig({c});
  for (double x = -3; x <= 3; x += 0.37)
    for (double z = -2; z <= 4; z += 0.41)
      for (double y = -6; y <= 4; y += 0.53) {
        const Vec3 p(x, y, z);
        EXPECT_EQ(c.sees(p), rig.views()[0].sees(p.cast<float>())) << p.transpose();
      }
}

TEST(CameraRig, JsonRoundTripAndFormsOfOrientation) {
  const CameraRig rig = CameraRig::random({}, 7);
  const auto path = test::temp_dir("rig") / "r.json";
  rig.save(path);
  const CameraRig back = CameraRig::load(path);
  ASSERT_EQ(back.size(), rig.size());
  EXPECT_EQ(back.name(), rig.name());
  for (int i = 0; i < rig.size(); ++i) {
    const Camera &a = rig.camera(i), &b = back.camera(i);
    EXPECT_EQ(a.name, b.name);
    EXPECT_TRUE(a.position.isApprox(b.position, 1e-12));
    EXPECT_TRUE(a.orientation.isApprox(b.orientation, 1e-12));
    EXPECT_DOUBLE_EQ(a.hfov_deg, b.hfov_deg);
    EXPECT_DOUBLE_EQ(a.vfov_deg, b.vfov_deg);
    EXPECT_DOUBLE_EQ(a.near_m, b.near_m);
    EXPECT_DOUBLE_EQ(a.far_m, b.far_m);
  }
  // look_at, orientation rows and a quaternion describe the same camera.
  const Camera ref = Camera::look_at("x", Vec3(3, 1, 2), Vec3(0, 0, 1));
  const Quat q(ref.orientation);
  const Mat3& R = ref.orientation;
  char text[2048];
  std::snprintf(text, sizeof text, R"({"defaults": {"hfov_deg": 50}, "cameras": [
    {"name": "a", "position": [3, 1, 2], "look_at": [0, 0, 1], "vfov_deg": 30, "near_m": 0.1, "far_m": 5},
    {"name": "b", "position": [3, 1, 2], "orientation": [[%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g], [%.17g, %.17g, %.17g]]},
    {"name": "c", "position": [3, 1, 2], "quaternion": [%.17g, %.17g, %.17g, %.17g]}]})",
                R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2), q.w(), q.x(), q.y(), q.z());
  const CameraRig three = CameraRig::from_json_text(text);
  ASSERT_EQ(three.size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(three.camera(i).orientation.isApprox(R, 1e-9)) << i;
    EXPECT_DOUBLE_EQ(three.camera(i).hfov_deg, 50);
  }
  EXPECT_DOUBLE_EQ(three.camera(0).vfov_deg, 30);
  EXPECT_DOUBLE_EQ(three.camera(0).far_m, 5);
  EXPECT_DOUBLE_EQ(three.camera(1).vfov_deg, 46);  // built-in default
}

TEST(CameraRig, BadJsonNamesFileCameraAndKey) {
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      CameraRig::from_json_text(text, "rig.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_EQ(e.file(), "rig.json");
    }
  };
  expect_error(R"({"cameras": [{"name": "c1", "look_at": [0,0,1]}]})", "'position' in camera 'c1'");
  expect_error(R"({"cameras": [{"name": "c1", "position": [1,0,1]}]})", "exactly one of");
  expect_error(R"({"cameras": [{"name": "c1", "position": [1,0,1], "look_at": [0,0,1], "hfov_deg": 190}]})", "hfov_deg");
  expect_error(R"({"cameras": [{"name": "c1", "position": [1,0,1], "look_at": [0,0,1], "far_m": 0.1}]})", "far_m");
  expect_error(R"({"cameras": [{"name": "c1", "position": [1,0,1], "orientation": [[1,0,0],[0,1,0],[0,0,2]]}]})",
               "not a rotation");
  expect_error(R"({"cameras": [{"name": "c1", "position": [1,0], "look_at": [0,0,1]}]})", "3 numbers");
  expect_error(R"({"cameras": []})", "empty");
  expect_error(R"({"cameras": [)", "malformed JSON");
  EXPECT_THROW(CameraRig::load("/nonexistent/rig.json"), Error);
  EXPECT_THROW(CameraRig::preset("ring13"), Error);
}

TEST(CameraRig, PresetsLoadAndMatchTheirRecipe) {
  const auto names = CameraRig::preset_names();
  for (const char* n : {"ring8", "ring12", "ring16", "sparse4", "sparse6"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  for (int n : {8, 12, 16}) {
    const CameraRig p = CameraRig::preset("ring" + std::to_string(n));
    const CameraRig r = CameraRig::ring(n);
    ASSERT_EQ(p.size(), n);
    for (int i = 0; i < n; ++i) {
      EXPECT_TRUE(p.camera(i).position.isApprox(r.camera(i).position, 1e-8));
      EXPECT_TRUE(p.camera(i).orientation.isApprox(r.camera(i).orientation, 1e-8));
      EXPECT_DOUBLE_EQ(p.camera(i).hfov_deg, r.camera(i).hfov_deg);
      EXPECT_DOUBLE_EQ(p.camera(i).far_m, r.camera(i).far_m);
    }
    int low = 0, high = 0;
    for (const auto& c : p.cameras()) (std::abs(c.position.z() - 1.6) < 1e-9 ? low : high)++;
    EXPECT_EQ(low, n / 2);
    EXPECT_EQ(high, n / 2);
  }
  EXPECT_EQ(CameraRig::preset("sparse4").size(), 4);
  EXPECT_EQ(CameraRig::preset("sparse6").size(), 6);
  const auto body = test::capture_body();
  for (const auto& n : names) {
    const CameraRig rig = CameraRig::preset(n);
    EXPECT_TRUE(rig.validate(body.get()).empty()) << n << ": " << join(rig.validate(body.get()));
    for (const auto& c : rig.cameras()) EXPECT_TRUE(c.sees(Vec3(0, 0, 1))) << n << " " << c.name;
  }
}

TEST(CameraRig, RandomRigsAreReproducibleAndInsideTheirRanges) {
  RandomRigOptions o;
  const CameraRig a = CameraRig::random(o, 42), b = CameraRig::random(o, 42), c = CameraRig::random(o, 43);
  ASSERT_EQ(a.size(), b.size());
  for (int i = 0; i < a.size(); ++i) EXPECT_EQ(a.camera(i).position, b.camera(i).position);
  EXPECT_FALSE(a.size() == c.size() && a.camera(0).position == c.camera(0).position);
  const auto body = test::capture_body();
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const CameraRig r = CameraRig::random(o, seed);
    ASSERT_GE(r.size(), o.min_cameras);
    ASSERT_LE(r.size(), o.max_cameras);
    for (const auto& cam : r.cameras()) {
      const double radius = cam.position.head<2>().norm();
      EXPECT_GE(radius, o.radius_min_m - 1e-9);
      EXPECT_LE(radius, o.radius_max_m + 1e-9);
      EXPECT_GE(cam.position.z(), o.height_min_m);
      EXPECT_LE(cam.position.z(), o.height_max_m);
      EXPECT_GE(cam.hfov_deg, o.hfov_min_deg);
      EXPECT_LE(cam.hfov_deg, o.hfov_max_deg);
      EXPECT_LT(cam.vfov_deg, cam.hfov_deg);
      EXPECT_GE(cam.far_m, o.far_min_m);
      EXPECT_LE(cam.far_m, o.far_max_m);
    }
    if (seed < 5) EXPECT_TRUE(r.validate(body.get()).empty()) << seed << ": " << join(r.validate(body.get()));
    else EXPECT_TRUE(r.validate().empty()) << seed << ": " << join(r.validate());
  }
  o.max_cameras = 2;
  EXPECT_THROW(CameraRig::random(o, 1), Error);  // max < min
}

TEST(CameraRig, ValidateWarnsAboutCamerasInsideTheBodyOrLookingAway) {
  const auto body = test::capture_body();
  std::vector<Camera> cams = CameraRig::ring(8).cameras();
  // Inside the chest of the rest body, below the shoulders: the procedural
  // body (no shared data) overlaps its closed parts at the neck and
  // shoulders, where a crossing-parity test sees two surfaces.
  const Vec3 chest = 0.5 * (body->rest_joints[body->skeleton.index_of("Spine")] +
                            body->rest_joints[body->skeleton.index_of("Spine1")]);
  cams.push_back(Camera::look_at("inside", chest, Vec3(0, -3, 1)));
  cams.push_back(Camera::look_at("away", Vec3(4, 0, 2), Vec3(8, 0, 2)));
  cams.push_back(Camera::look_at("tooshort", Vec3(0, 30, 2), Vec3(0, 0, 1)));
  cams.push_back(Camera::look_at("cam01", Vec3(0, -4, -0.5), Vec3(0, 0, 1)));
  const CameraRig rig(cams, "bad");
  const auto w = rig.validate(body.get());
  EXPECT_TRUE(any_contains(w, "camera 'inside' is inside the body")) << join(w);
  EXPECT_TRUE(any_contains(w, "camera 'away' sees no point of the capture volume")) << join(w);
  EXPECT_TRUE(any_contains(w, "camera 'tooshort' sees no point")) << join(w);
  EXPECT_TRUE(any_contains(w, "duplicate name")) << join(w);
  EXPECT_TRUE(any_contains(w, "below the floor")) << join(w);
  for (int i = 2; i <= 8; ++i) EXPECT_FALSE(any_contains(w, "cam0" + std::to_string(i))) << join(w);
  // Without a body there is nothing to be inside.
  EXPECT_FALSE(any_contains(rig.validate(), "inside the body"));
  EXPECT_TRUE(any_contains(CameraRig({cams[0]}).validate(), "1 camera(s)"));
}

TEST(CameraRig, FormatsDocExampleLoads) {
  std::ifstream in(test::source_dir() / "docs" / "FORMATS.md");
  std::string doc((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto sec = doc.find("## Camera rig JSON");
  ASSERT_NE(sec, std::string::npos);
  const auto a = doc.find("```json\n", sec), b = doc.find("```", a + 8);
  ASSERT_NE(a, std::string::npos);
  const CameraRig rig = CameraRig::from_json_text(doc.substr(a + 8, b - a - 8), "FORMATS.md");
  ASSERT_EQ(rig.size(), 3);
  for (const auto& c : rig.cameras()) EXPECT_TRUE(c.sees(Vec3(0, 0, 1))) << c.name;
  EXPECT_DOUBLE_EQ(rig.camera(1).hfov_deg, 70);
  EXPECT_TRUE(rig.camera(2).forward().isApprox(Vec3(1, 0, 0), 1e-9));
  EXPECT_TRUE(rig.validate().empty());
}
