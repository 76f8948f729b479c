#pragma once
// Shared fixtures of the train tests: the tiny synthetic dataset (three
// copies of the built-in walk, split train / val / test, procedural bodies,
// 30 frames), the tiny training options, a synthetic SolverConfig, log.csv
// readers, and one torch thread for the whole binary (robust when the cores
// are shared).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "openmocap/core/assets.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/dataset/synth.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/train/cpu_runtime.hpp"
#include "openmocap/train/trainer.hpp"
#include "test_data.hpp"

namespace omc::test {

struct TorchOneThread : ::testing::Environment {
  void SetUp() override { train::configure_cpu_runtime({.threads = 1}); }
};
inline const auto* const kTorchOneThread = ::testing::AddGlobalTestEnvironment(new TorchOneThread);

/// Built once per test binary, under temp_dir("train_data").
inline const std::filesystem::path& tiny_dataset() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path root = temp_dir("train_data");
    // The motion ids (and so every shard's seed) come from the folder name:
    // a fixed one, so that each test process gets the same shards.
    const std::filesystem::path folder = root / "tiny";
    std::filesystem::create_directories(folder);
    std::vector<std::filesystem::path> motions;
    for (const char* name : {"walk_a", "walk_b", "walk_c"}) {
      std::filesystem::copy_file(assets_dir() / "motions" / "walk.bvh", folder / (std::string(name) + ".bvh"));
      motions.push_back(folder / (std::string(name) + ".bvh"));
    }
    SynthOptions o;
    o.motions = motions;
    o.out = root / "data";
    o.body = BodyKind::Procedural;
    o.max_frames = 30;
    o.shapes = 1;
    o.seed = 3;
    o.progress = false;
    o.warn = [](const std::string&) {};
    run_synth(o);
    return o.out;
  }();
  return dir;
}

/// Two epochs of three steps of 8 frames, a 16-wide one-block model.
inline TrainOptions tiny_train_options(const std::filesystem::path& out, const std::string& arch = "openmocap") {
  TrainOptions o;
  o.arch = arch;
  o.data = {tiny_dataset()};
  o.out = out;
  o.width = 16;
  o.depth = 1;
  o.rot_depth = 1;
  o.heads = 2;
  o.batch = 8;
  o.epoch_steps = 3;
  o.epochs = 2;
  o.warmup_steps = 2;
  o.val_frames = 10;
  o.threads = 1;
  o.progress = false;
  o.seed = 7;
  return o;
}

/// K markers M0.., J joints J0.. in a binary tree, random rest markers.
inline SolverConfig synthetic_config(int K, int J, int width, int depth, int rot_depth, int heads,
                                     bool joint_tokens = true) {
  SolverConfig c;
  c.width = width;
  c.depth = depth;
  c.heads = heads;
  c.mlp_ratio = 2;
  c.rot_depth = rot_depth;
  c.use_joint_tokens = joint_tokens;
  c.layout = "synthetic";
  // fmt, not "M" + std::to_string: GCC 12 warns falsely (-Wrestrict, bug 105329) on the inlined concatenation.
  for (int k = 0; k < K; ++k) c.marker_names.push_back(fmt::format("M{}", k));
  for (int j = 0; j < J; ++j) {
    c.joint_names.push_back(fmt::format("J{}", j));
    c.parents.push_back(j == 0 ? -1 : (j - 1) / 2);
  }
  c.reference_indices = {0, 1, 2, 3, 4, 5};
  std::mt19937 rng(17);
  std::normal_distribution<double> n(0, 0.3);
  for (int k = 0; k < K; ++k) c.rest_markers.emplace_back(n(rng), n(rng), 0.8 * n(rng));
  return c;
}

/// Non-empty lines of a file (log.csv: header + one row per epoch).
inline int csv_rows(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  int n = 0;
  while (std::getline(in, line))
    if (!line.empty()) ++n;
  return n;
}

/// The `loss` column of log.csv, one value per epoch.
inline std::vector<double> csv_losses(const std::filesystem::path& p) {
  std::vector<double> out;
  const std::string text = read_file(p);
  for (const auto lv : split_lines(text)) {
    const std::string line(lv);
    if (line.empty() || line.rfind("step", 0) == 0) continue;
    // step,epoch,lr,samples,seconds,loss,...
    size_t pos = 0;
    for (int i = 0; i < 5; ++i) pos = line.find(',', pos) + 1;
    out.push_back(std::stod(line.substr(pos)));
  }
  return out;
}

}  // namespace omc::test
