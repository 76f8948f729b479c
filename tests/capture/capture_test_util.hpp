#pragma once
// Shared fixtures of the capture tests: the MakeHuman body (procedural when
// the shared data is missing), cmu41 markers on it, CMU motions retargeted
// onto it.
#include <memory>
#include <string>
#include <vector>

#include "openmocap/body/body.hpp"
#include "openmocap/body/makehuman.hpp"
#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/body/procedural.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/retarget.hpp"
#include "test_data.hpp"

namespace omc::test {

inline std::shared_ptr<const BodyInstance> capture_body() {
  static std::shared_ptr<const BodyInstance> body = [] {
    const auto dir = data_dir() / "body" / "makehuman";
    if (makehuman_available(dir)) return MakeHumanModel(dir).build();
    return ProceduralModel().build();
  }();
  return body;
}

inline const std::vector<AttachedMarker>& capture_markers() {
  static std::vector<AttachedMarker> m = attach_markers(*capture_body(), MarkerLayout::builtin("cmu41"));
  return m;
}

/// A CMU take (relative to the shared data folder) retargeted onto the body.
inline Motion capture_motion(const std::string& relative) {
  const auto& body = *capture_body();
  MotionFile file = read_motion(data_path(relative));
  RetargetOptions o;
  o.target_rest_root_height = body.rest_joints[0].z();
  return retarget(file.motion, file.skeleton, body.skeleton, o);
}

}  // namespace omc::test
