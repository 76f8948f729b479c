#pragma once
// A body built in code (no files): tapered capsules around the 31 CMU bones
// in the CMU T-pose, each a closed surface, skinned by distance to the bone
// segments. The embedded default when MakeHuman assets are absent.
#include "openmocap/body/body.hpp"

namespace omc {

struct ProceduralOptions {
  int segments_around = 24;  ///< vertices per ring
  int cap_rings = 6;         ///< rings per hemispherical cap
  int body_rings = 8;        ///< rings along the tapered part
};

class ProceduralModel final : public BodyModel {
 public:
  explicit ProceduralModel(const BodyShape& default_shape = {}, const ProceduralOptions& options = {});
  using BodyModel::build;
  BodyKind kind() const override { return BodyKind::Procedural; }
  std::shared_ptr<const BodyInstance> build(const BodyShape& shape) const override;

 private:
  ProceduralOptions options_;
};

}  // namespace omc
