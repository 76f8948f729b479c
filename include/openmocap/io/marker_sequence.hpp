#pragma once
// A labelled marker take as every reader hands it to the rest of the code:
// positions in metres, one visibility flag per sample (a missing marker is a
// `false` here, never a magic coordinate).
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace omc {

struct MarkerSequence {
  std::vector<std::string> labels;  ///< K marker labels, file order
  double fps = 0.0;                 ///< frames per second
  int frames = 0;                   ///< F
  /// F*K positions in metres, frame-major: positions[f * K + k].
  /// Samples with visible == 0 hold (0, 0, 0) and must not be used.
  std::vector<Eigen::Vector3f> positions;
  /// F*K flags: 1 observed, 0 missing (gap).
  std::vector<std::uint8_t> visible;
  /// F*K residuals in metres where the format has them (C3D), else empty.
  /// A visible sample with residual 0 was gap-filled by the capture software.
  std::vector<float> residual;
  std::string source_format;        ///< "c3d", "sfu", "trc", ...
  std::string up_axis = "unknown";  ///< axis the file calls up, when known

  int marker_count() const { return static_cast<int>(labels.size()); }
  const Eigen::Vector3f& at(int frame, int marker) const {
    return positions[static_cast<size_t>(frame) * labels.size() + marker];
  }
  bool is_visible(int frame, int marker) const {
    return visible[static_cast<size_t>(frame) * labels.size() + marker] != 0;
  }
  /// Fraction of samples that are missing (0 when empty).
  double missing_fraction() const;
};

}  // namespace omc
