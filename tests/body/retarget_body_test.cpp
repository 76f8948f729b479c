// CMU motions retargeted onto the bodies keep the feet near the floor.
#include <gtest/gtest.h>

#include <algorithm>

#include "body_test_util.hpp"
#include "openmocap/body/makehuman.hpp"
#include "openmocap/body/procedural.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/skeleton/retarget.hpp"
#include "test_data.hpp"

#if __has_include("openmocap/io/motion_file.hpp")
#include "openmocap/io/motion_file.hpp"
#define OMC_HAVE_READ_MOTION 1
#endif

using namespace omc;

namespace {
/// Median over sampled frames of the lowest skinned vertex z.
double median_floor(const BodyInstance& body, const Skeleton& src, const Motion& motion, int frames) {
  RetargetOptions options;
  options.target_rest_root_height = body.rest_joints[0].z();
  Motion m = retarget(motion, src, body.skeleton, options);
  SkinWorkspace ws;
  Pose pose;
  std::vector<double> lows;
  for (int f = 0; f < std::min(frames, m.frames); f += 10) {
    forward_kinematics(body.skeleton, m, f, pose);
    skin(body, pose, ws);
    lows.push_back(test::min_z(ws.vertices));
  }
  std::nth_element(lows.begin(), lows.begin() + lows.size() / 2, lows.end());
  return lows[lows.size() / 2];
}
}  // namespace

TEST(RetargetBody, RestMotionOfAnotherBodyStandsOnTheFloor) {
  // Source: a short procedural body standing in its rest pose.
  BodyShape small;
  small.height = 0;
  auto src = ProceduralModel().build(small);
  Motion m = Motion::identity(20, src->joint_count(), 120);
  for (auto& r : m.root_positions) r = src->rest_joints[0];
  BodyShape tall;
  tall.height = 1;
  auto dst = ProceduralModel().build(tall);
  EXPECT_NEAR(median_floor(*dst, src->skeleton, m, 20), 0.0, 0.03);
  if (test::have_data()) {
    auto mh = MakeHumanModel(test::data_path("body/makehuman")).build();
    const double z = median_floor(*mh, src->skeleton, m, 20);
    std::printf("procedural rest -> MakeHuman: lowest vertex z %.3f m\n", z);
    // measured 0.000 with grounding (0.058 by leg-length scaling alone)
    EXPECT_NEAR(z, 0.0, 0.02);
  }
}

#ifdef OMC_HAVE_READ_MOTION
TEST(RetargetBody, CmuWalkKeepsFeetNearTheFloor) {
  OMC_REQUIRE_DATA();
  auto file = read_motion(test::data_path("motions/cmu-asfamc/02_01.amc"));
  auto proc = ProceduralModel().build();
  const double zp = median_floor(*proc, file.skeleton, file.motion, 300);
  auto mh = MakeHumanModel(test::data_path("body/makehuman")).build();
  const double zm = median_floor(*mh, file.skeleton, file.motion, 300);
  std::printf("CMU 02_01 walk: median lowest vertex z: procedural %.3f m, MakeHuman %.3f m\n", zp, zm);
  // measured 0.023 / 0.014 with grounding (0.040 / 0.082 by leg-length scaling alone)
  EXPECT_NEAR(zp, 0.0, 0.04);
  EXPECT_NEAR(zm, 0.0, 0.04);
}
#endif
