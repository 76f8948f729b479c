#pragma once
// Deterministic random helpers: the same numbers from the same seed on every
// standard library (std's distributions are implementation-defined, and a
// dataset must be the same wherever it is generated).
#include <cstdint>
#include <random>

namespace omc {

double uniform01(std::mt19937_64& rng);        ///< [0, 1), 53 bits
double standard_normal(std::mt19937_64& rng);  ///< Box-Muller, 2 uniforms
std::uint64_t splitmix64(std::uint64_t x);

}  // namespace omc
