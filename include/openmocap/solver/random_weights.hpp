#pragma once
// Random solver weights: every parameter SolverModel::from_weights expects
// (the names and shapes of src/train/nets.cpp), drawn from N(0, stddev).
// For tests and benchmarks that need a model of a given architecture
// without training one; the outputs mean nothing.
#include "openmocap/core/npz.hpp"
#include "openmocap/solver/model_config.hpp"

namespace omc {

NpzArchive random_solver_weights(const SolverConfig& config, unsigned seed = 1, float stddev = 0.3f);

}  // namespace omc
