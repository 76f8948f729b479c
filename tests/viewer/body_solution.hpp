#pragma once
// A synthetic solve result of a real body skeleton (the procedural body's 31
// CMU joints): the T-pose body walks a circle, turning with it and swinging
// arms and legs, with one marker per joint (all visible). Joints and world
// rotations come from FK, so `openmocap view --mesh procedural` skins the
// body exactly onto them.
#include <cmath>
#include <string>

#include "openmocap/body/body.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/motion.hpp"

namespace omc::test {

inline Json body_solution(const BodyInstance& body, int frames, double fps) {
  const Skeleton& sk = body.skeleton;
  const int J = sk.size();
  Motion m = Motion::identity(frames, J, fps);
  auto swing = [&](const char* name, const Vec3& axis, double amp, double phase) {
    if (const auto j = sk.find(name))
      for (int f = 0; f < frames; ++f)
        m.rotation(f, *j) = Quat(Eigen::AngleAxisd(amp * std::sin(16 * M_PI * f / frames + phase), axis));
  };
  for (int f = 0; f < frames; ++f) {
    const double a = 2 * M_PI * f / frames;  // one lap per take
    m.root_positions[f] = Vec3(1.2 * std::cos(a), 1.2 * std::sin(a), body.rest_joints[0].z());
    // The body faces -Y at rest; turn it to face along the circle (+a + pi).
    m.rotation(f, 0) = Quat(Eigen::AngleAxisd(a + M_PI, Vec3::UnitZ()));
  }
  swing("LeftArm", Vec3::UnitY(), 0.5, 0);
  swing("RightArm", Vec3::UnitY(), 0.5, M_PI);
  swing("LeftUpLeg", Vec3::UnitX(), 0.4, M_PI);
  swing("RightUpLeg", Vec3::UnitX(), 0.4, 0);
  Json j = {{"format", "openmocap-solve"}, {"version", 1}, {"source", "body_take.c3d"}, {"fps", fps},
            {"frames", frames}};
  Json names = Json::array(), parents = Json::array(), markers_n = Json::array();
  for (int b = 0; b < J; ++b) {
    names.push_back(sk.name(b));
    parents.push_back(sk.parent(b));
    markers_n.push_back("M_" + sk.name(b));
  }
  j["joint_names"] = names;
  j["parents"] = parents;
  j["marker_names"] = markers_n;
  for (const char* key : {"valid", "joints", "rotations", "markers"}) j[key] = Json::array();
  for (int f = 0; f < frames; ++f) {
    const Pose p = forward_kinematics(sk, m, f);
    Json& jf = j["joints"].emplace_back(Json::array());
    Json& rf = j["rotations"].emplace_back(Json::array());
    Json& mf = j["markers"].emplace_back(Json::array());
    for (int b = 0; b < J; ++b) {
      const Vec3& x = p.positions[b];
      const Quat& q = p.rotations[b];
      jf.push_back({x.x(), x.y(), x.z()});
      rf.push_back({q.w(), q.x(), q.y(), q.z()});
      const Vec3 mk = x + q * Vec3(0, -0.06, 0.02);  // a marker in front of the joint
      mf.push_back({mk.x(), mk.y(), mk.z()});
    }
    j["valid"].push_back(true);
  }
  j["input_markers"] = j["markers"];  // all visible, where the solver put them
  return j;
}

}  // namespace omc::test
