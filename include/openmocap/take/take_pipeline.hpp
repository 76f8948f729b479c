#pragma once
// A real take end to end (what `openmocap solve TAKE --out-dir DIR` runs):
// read (C3D, TRC, SFU text, npz) -> label map -> units / up axis -> slice ->
// solve -> BVH, JSON, filled C3D, glTF, QA report (HTML + JSON).
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/take/exports.hpp"
#include "openmocap/take/qa_report.hpp"
#include "openmocap/take/take_frame.hpp"

namespace omc {

struct TakeRunOptions {
  std::filesystem::path input;
  std::filesystem::path out_dir;  ///< files are out_dir/<name>.* (name = input stem)
  std::string name;               ///< default: the input's stem
  std::filesystem::path label_map;  ///< optional layout map file (JSON)
  TakeReadOptions read;           ///< min matched fraction, layout check
  TakeFrameOptions frame;         ///< --units, --up
  int first = 0;                  ///< first frame solved (0-based)
  int frames = -1;                ///< frames solved (-1: to the end)
  int batch = 256;
  SolveOptions solve;             ///< e.g. mirror_average (--mirror-average)
  BvhExportOptions bvh;
  GltfExportOptions gltf;
  QaOptions qa;
  /// Any of "bvh", "json", "c3d", "gltf", "qa" (the default: all).
  std::set<std::string> formats = {"bvh", "json", "c3d", "gltf", "qa"};
};

/// Parses "bvh,json,..."; throws omc::Error naming an unknown format.
std::set<std::string> parse_take_formats(const std::string& list);

struct TakeRunResult {
  Take take;
  TakeSolution solution;
  TakeFrameReport frame;
  Json qa;                                    ///< the QA report (also when not written)
  std::vector<std::filesystem::path> written; ///< in the order written
  std::vector<std::string> notes;             ///< labels, units, axes, invalid frames
};

/// Runs the whole workflow with `model`. Throws omc::Error for bad input.
TakeRunResult run_take(const SolverModel& model, const TakeRunOptions& options);

}  // namespace omc
