#include "openmocap/io/marker_sequence.hpp"

namespace omc {

double MarkerSequence::missing_fraction() const {
  if (visible.empty()) return 0.0;
  size_t missing = 0;
  for (auto v : visible) missing += (v == 0);
  return static_cast<double>(missing) / static_cast<double>(visible.size());
}

}  // namespace omc
