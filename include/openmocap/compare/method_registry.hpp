#pragma once
// The methods `openmocap compare` runs, one registry entry each. A method is
// asked for a whole window of one shard in time order (the sequence
// methods, IK and neighbour fill, need it); the per-frame learned methods
// solve the frames in batches. Every method sees the same frames and the
// same input (a test condition, compare/test_conditions.hpp).
//
// --solvers entries: `KIND[@TAG][=ARG]`. KIND picks the registry entry;
// the row label is `KIND@TAG` (or KIND), so that two models of one kind can
// be compared; ARG is the entry's argument (a model folder; see each
// entry's description). No libtorch in this header.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/solver_model.hpp"

namespace omc {

/// One window of one shard under one test condition.
struct MethodInput {
  /// Ground truth of the window's shard: only for methods calibrated from it
  /// (ik-gt), never as solver input.
  const Shard* shard = nullptr;
  std::string shard_file;   ///< unique per shard (a cache key)
  std::string condition;    ///< condition_name()
  int first_frame = 0;      ///< window start in the shard
  int frames = 0, markers = 0;
  const Vec3f* positions = nullptr;       ///< frames * K, NaN where hidden
  const std::uint8_t* visible = nullptr;  ///< frames * K
  double fps = 120.0;
};

class CompareMethod {
 public:
  virtual ~CompareMethod() = default;
  /// Names and parents it solves for (the card of its model or template).
  virtual const SolverConfig& config() const = 0;
  /// Untimed work per window before solve (subject calibration).
  virtual void prepare(const MethodInput& input) {}
  /// out.size() = input.frames; a frame it cannot solve has valid = false.
  virtual void solve(const MethodInput& input, std::vector<SolverModel::Output>& out) = 0;
  /// Seconds of the last solve call that were per-window setup inside it
  /// (a calibration the method cannot do in prepare): counted as setup,
  /// not as solve time.
  virtual double last_solve_setup_seconds() const { return 0.0; }
  /// Free-form facts for the JSON (arch, model folder, options).
  virtual Json info() const { return Json::object(); }
};

/// Shared settings of the sequence methods.
struct MethodSettings {
  /// Template / model folder when an entry's ARG is empty.
  std::filesystem::path default_model;
  int calib_frames = 240;        ///< calibration segment: the window's first N frames
  int calib_solve_frames = 40;   ///< marker calibration: frames in the joint problem
  int ik_iterations = 20;        ///< LM iterations per frame
  int batch = 256;               ///< learned methods: frames per solve call (as eval)
};

/// A parsed --solvers entry.
struct MethodSpec {
  std::string text;   ///< as given
  std::string label;  ///< row label: KIND or KIND@TAG
  std::string kind;
  std::string arg;    ///< may be empty
};

struct MethodKind {
  std::string name;
  /// Table it belongs to beside Table 1: "ablation" (Table 2) or "".
  std::string group;
  bool sequential = false;  ///< needs the frames in time order
  std::string description;  ///< one line for --help and the documents
  std::function<std::unique_ptr<CompareMethod>(const MethodSpec&, const MethodSettings&)> make;
  /// Calibrates its subject from the window's ground truth (MethodInput::
  /// shard): it cannot run on a real take, which has none (compare
  /// --real-take skips it; ik-gt, hybrid).
  bool needs_ground_truth = false;
};

/// Every registered kind (the order of --help).
const std::vector<MethodKind>& method_kinds();
/// Throws omc::Error("compare: unknown method 'x' in --solvers entry '...' (known: ...)").
const MethodKind& find_method_kind(const std::string& name, const std::string& entry);
/// Parses one entry; throws omc::Error for an empty kind/tag/arg or an
/// unknown kind.
MethodSpec parse_method_spec(const std::string& text);
/// Parses every entry; throws omc::Error for a label given twice.
std::vector<MethodSpec> parse_method_specs(const std::vector<std::string>& entries);
/// The method of a spec (loads models, checks the card's architecture);
/// throws omc::Error naming the folder when it has no model card.
std::unique_ptr<CompareMethod> make_method(const MethodSpec& spec, const MethodSettings& settings);

}  // namespace omc
