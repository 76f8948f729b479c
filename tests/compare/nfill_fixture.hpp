#pragma once
// A tiny neighbour-fill model folder (two epochs of three steps on the
// train fixtures' tiny dataset, ground-truth subject on 20 frames), trained
// once per test process.
#include <filesystem>

#include "../train/train_fixtures.hpp"
#include "openmocap/baselines/neighbour_fill_net.hpp"

namespace omc::test {

inline const std::filesystem::path& tiny_neighbour_fill_model() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path out = temp_dir("compare_nfill");
    TrainOptions t = tiny_train_options(out, "neighbour-fill");
    t.dense_width = 32;
    t.dense_blocks = 1;
    NeighbourFillNetOptions o;
    o.calibration_frames = 20;
    set_neighbour_fill_transform(t, o);
    run_training(t);
    return out / "model";
  }();
  return dir;
}

}  // namespace omc::test
