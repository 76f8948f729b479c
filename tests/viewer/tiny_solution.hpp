#pragma once
// A small synthetic solve result ("openmocap-solve" JSON) for the viewer
// tests: a stick figure walking on a circle, so that two moments of the take
// look different; one marker is missing for a while (filled), one is shifted
// away from its reconstruction, and a camera rig surrounds it.
#include <cmath>

#include "openmocap/core/json.hpp"

namespace omc::test {

inline Json tiny_solution(int frames = 240, double fps = 60.0) {
  const char* joint_names[] = {"Hips", "Spine", "Head", "LeftArm", "LeftHand", "RightArm", "RightHand",
                               "LeftLeg", "LeftFoot", "RightLeg", "RightFoot"};
  const int parents[] = {-1, 0, 1, 1, 3, 1, 5, 0, 7, 0, 9};
  // Joint offsets in the body frame (x: right, y: forward, z: up), metres.
  const double body[][3] = {{0, 0, 1.0},    {0, 0, 1.45},    {0, 0, 1.7},   {-0.2, 0, 1.4},
                            {-0.5, 0, 1.3}, {0.2, 0, 1.4},   {0.5, 0, 1.3}, {-0.1, 0, 0.55},
                            {-0.1, 0, 0.05}, {0.1, 0, 0.55}, {0.1, 0, 0.05}};
  const int J = 11;  // one marker per joint
  Json j;
  j["format"] = "openmocap-solve";
  j["version"] = 1;
  j["source"] = "tiny_take.c3d";
  j["fps"] = fps;
  j["frames"] = frames;
  Json jn = Json::array(), mn = Json::array(), par = Json::array();
  for (int i = 0; i < J; ++i) {
    jn.push_back(joint_names[i]);
    par.push_back(parents[i]);
    mn.push_back(std::string("M_") + joint_names[i]);
  }
  j["joint_names"] = jn;
  j["parents"] = par;
  j["marker_names"] = mn;
  Json joints = Json::array(), markers = Json::array(), input = Json::array(), valid = Json::array(),
       rotations = Json::array();
  for (int f = 0; f < frames; ++f) {
    const double a = 2.0 * M_PI * f / frames;  // one lap per take
    const double cx = 1.2 * std::cos(a), cy = 1.2 * std::sin(a);
    const double hx = -std::sin(a), hy = std::cos(a);  // heading
    const double rx = hy, ry = -hx;                     // right
    const double swing = 0.25 * std::sin(8 * a);
    Json jf = Json::array(), mf = Json::array(), inf = Json::array(), rf = Json::array();
    for (int i = 0; i < J; ++i) {
      double fwd = (i == 4 || i == 8) ? swing : (i == 6 || i == 10) ? -swing : 0.0;
      const double x = cx + rx * body[i][0] + hx * fwd, y = cy + ry * body[i][0] + hy * fwd, z = body[i][2];
      jf.push_back({x, y, z});
      rf.push_back({1.0, 0.0, 0.0, 0.0});
      const double mx = x + 0.04 * rx, my = y + 0.04 * ry, mz = z + 0.03;
      mf.push_back({mx, my, mz});
      if (i == 4 && f >= frames / 8 && f < frames / 2)
        inf.push_back(nullptr);  // occluded: the solver filled it
      else if (i == 2)
        inf.push_back({mx, my, mz + 0.12});  // 12 cm off: a shifted marker
      else
        inf.push_back({mx + 0.004, my, mz});
    }
    joints.push_back(jf);
    rotations.push_back(rf);
    markers.push_back(mf);
    input.push_back(inf);
    valid.push_back(true);
  }
  j["valid"] = valid;
  j["joints"] = joints;
  j["rotations"] = rotations;
  j["markers"] = markers;
  j["input_markers"] = input;
  Json cams = Json::array();
  for (int c = 0; c < 4; ++c) {
    const double b = M_PI / 4 + c * M_PI / 2;
    cams.push_back({{"name", "cam" + std::to_string(c + 1)},
                    {"position", {3.0 * std::cos(b), 3.0 * std::sin(b), 2.4}},
                    {"look_at", {0.0, 0.0, 1.0}}});
  }
  j["cameras"] = cams;
  return j;
}

}  // namespace omc::test
