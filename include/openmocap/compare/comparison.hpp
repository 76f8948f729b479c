#pragma once
// One comparison run (`openmocap compare`): every method of --solvers on the
// same test frames under every test condition, scored with
// solver/metrics.hpp exactly as `openmocap eval` scores (JPE cm over all
// joints, JOE deg over the non-leaf joints, marker error over the hidden and
// the visible markers, world frame, no alignment), overall and in the
// per-frame occlusion buckets of train/evaluation.hpp.
//
// Frames: the shards of `split` in every data folder, in manifest order;
// with max_shards, that many evenly spaced among them (index i * n / N);
// of each, the contiguous window [0, max_frames) (all frames when 0), so
// that the sequence methods run on consecutive frames and every method
// scores the same ones. A frame whose condition input has no visible marker
// is left out for every method (counted as excluded_frames); a frame a
// method returns invalid is counted as its invalid_frames and not scored.
//
// Speed: wall time of the solve calls only (not the per-window prepare,
// i.e. calibration, reported as setup_seconds), one thread (libtorch set to
// one thread; Eigen and Ceres run single-threaded here).
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "openmocap/compare/method_registry.hpp"
#include "openmocap/compare/test_conditions.hpp"
#include "openmocap/core/json.hpp"

namespace omc {

struct CompareOptions {
  std::vector<std::filesystem::path> data;
  std::vector<std::string> solvers;  ///< --solvers entries (method_registry.hpp)
  std::string split = "test";
  int max_shards = 0;  ///< 0: every shard of the split
  int max_frames = 0;  ///< 0: every frame; else the window [0, N)
  std::vector<ConditionKind> conditions = all_conditions();
  ConditionOptions condition;
  MethodSettings methods;
  /// Condition of the Fig. 8 analogue (error against occlusion).
  ConditionKind figure_condition = ConditionKind::RayRandom;
  std::string command;  ///< the command line, recorded in the result
  /// Progress lines (one per shard and method); null: quiet.
  std::function<void(const std::string&)> log;
};

/// Runs it. Throws omc::Error when a folder has no manifest, the split has
/// no shard in any folder, an entry is bad (unknown kind, missing model
/// folder), or a shard's markers/joints differ from a method's model.
/// JSON: docs/FORMATS.md "Compare output".
Json run_comparison(const CompareOptions& options);

/// Label of the machine for the speed table (CPU model, logical cores).
std::string machine_description();

}  // namespace omc
