#pragma once
// Internal to the ray casters: backend factories and shared checks.
#include <array>
#include <memory>

#include "openmocap/capture/raycaster.hpp"

namespace omc::detail {
std::unique_ptr<Raycaster> make_bruteforce_raycaster();
std::unique_ptr<Raycaster> make_embree_raycaster();  // nullptr without Embree
/// Throws omc::Error for negative sizes or out-of-range vertex indices.
void validate_mesh(int n_vertices, const std::array<int, 3>* triangles, int n_triangles);
}  // namespace omc::detail
