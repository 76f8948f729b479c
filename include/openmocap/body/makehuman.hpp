#pragma once
// The MakeHuman body (hm08 base mesh, macro targets, MPFB2 cmu_mb rig and
// weights) from ../shared/data/body/makehuman. See docs/FORMATS.md
// "MakeHuman body" for what is read and how the rest pose is corrected.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/body/body.hpp"

namespace omc {

/// One macro target and its blending weight (MakeHuman's rules).
struct MacroTargetWeight {
  std::string path;  ///< relative to the assets dir, e.g. "targets/macrodetails/caucasian-female-young.target.gz"
  double weight = 0;
};
/// The targets with nonzero weight for a shape (throws omc::Error for a bad
/// shape or age < 0.1875, which needs the baby targets that are not shipped).
std::vector<MacroTargetWeight> macro_target_weights(const BodyShape& shape);

/// Offsets of a target file: 0-based vertex indices and dm offsets.
struct MorphTarget {
  std::vector<int> indices;
  std::vector<Vec3f> offsets;
};
/// Parses target text ("index dx dy dz" lines, '#' comments); errors name
/// `source` and the line. Indices must be < vertex_count.
MorphTarget parse_target(std::string_view text, const std::string& source, int vertex_count);

class MakeHumanModel final : public BodyModel {
 public:
  /// Loads mesh, rig and weights now (throws omc::Error naming a missing or
  /// bad file); targets are loaded on demand and cached per path.
  explicit MakeHumanModel(const std::filesystem::path& assets_dir, const BodyShape& default_shape = {});
  ~MakeHumanModel() override;
  using BodyModel::build;
  BodyKind kind() const override { return BodyKind::MakeHuman; }
  std::shared_ptr<const BodyInstance> build(const BodyShape& shape) const override;
  const std::filesystem::path& assets_dir() const;

  /// The files the model needs at construction (relative to assets_dir).
  static const std::vector<std::string>& required_files();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace omc
