#include "openmocap/solver/alignment.hpp"

#include <algorithm>
#include <vector>

#include "openmocap/core/error.hpp"

namespace omc {
namespace {
double median_of(double* v, int n) {
  std::nth_element(v, v + n / 2, v + n);
  double hi = v[n / 2];
  if (n % 2) return hi;
  double lo = *std::max_element(v, v + n / 2);
  return 0.5 * (lo + hi);
}
}  // namespace

int robust_centre(const Vec3f* markers, const std::uint8_t* visible, int K, Vec3& centre,
                  double* scratch) {
  int n = 0;
  for (int k = 0; k < K; ++k)
    if (marker_usable(markers[k], visible[k])) ++n;
  centre.setZero();
  if (n == 0) return 0;
  for (int a = 0; a < 3; ++a) {
    int i = 0;
    for (int k = 0; k < K; ++k)
      if (marker_usable(markers[k], visible[k])) scratch[i++] = markers[k][a];
    centre[a] = median_of(scratch, n);
  }
  return n;
}

int robust_centre(const Vec3f* markers, const std::uint8_t* visible, int K, Vec3& centre) {
  std::vector<double> s(static_cast<size_t>(std::max(K, 1)));
  return robust_centre(markers, visible, K, centre, s.data());
}

Vec3 median_centre(std::span<const Vec3> points) {
  Vec3 c = Vec3::Zero();
  if (points.empty()) return c;
  std::vector<double> s(points.size());
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < points.size(); ++i) s[i] = points[i][a];
    c[a] = median_of(s.data(), static_cast<int>(s.size()));
  }
  return c;
}

RigidTransform align_to_reference(std::span<const Vec3> predicted,
                                  std::span<const int> reference_indices,
                                  std::span<const Vec3> target) {
  if (reference_indices.size() != target.size())
    throw Error("align_to_reference: reference indices and target differ in size");
  constexpr size_t kMax = 64;
  Vec3 from[kMax];
  const size_t n = std::min(kMax, reference_indices.size());
  for (size_t i = 0; i < n; ++i) from[i] = predicted[static_cast<size_t>(reference_indices[i])];
  return kabsch(std::span<const Vec3>(from, n), target.first(n)).transform;
}

}  // namespace omc
