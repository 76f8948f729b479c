#pragma once
// The sequence baselines on a dataset shard, for comparisons (`openmocap
// compare`, `openmocap eval`). Each method is a ShardSolver: given a shard
// (dataset/shard.hpp) and frame indices (empty: all), it writes one
// SolverModel::Output per requested frame (world joints, world rotations,
// markers; the contract of SolverModel::solve_batch), which
// evaluate_shard_frames / evaluate_datasets (train/evaluation.hpp) score
// against the shard's J_t, J_R, M and its visibility, as the network's.
//
// The methods need time order (warm starts, temporal fill): they solve the
// shard from frame 0 to the last requested frame, then pick the frames.
// `valid` is "the frame had at least one usable marker" (the network's
// convention), so every method is scored on the same frames; a frame
// without one still gets a pose (the previous frame's).
//
// Subject per shard (SubjectSource): Rest = the shard's own body T-pose
// (rest_joints, rest_markers: its bone lengths, and marker offsets of the
// rest pose on the layout's first listed bone); GroundTruth (default) =
// calibrate_subject(Rest subject, the shard, GroundTruth) over the first
// calibration.frames frames (bone offsets from J_t / J_R, marker offsets and
// bones from M); Markers = calibrate_subject(template, the shard's M1,
// Markers), which needs a template (e.g. subject_from_model_card) and takes
// 10-30 s per shard.
#include <functional>
#include <string>
#include <vector>

#include "openmocap/baselines/calibration.hpp"
#include "openmocap/baselines/hybrid.hpp"
#include "openmocap/baselines/ik_solver.hpp"
#include "openmocap/baselines/neighbour_fill.hpp"
#include "openmocap/baselines/subject.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

struct Shard;

/// Same type as train/evaluation.hpp's ShardSolver.
using ShardSolver =
    std::function<void(const Shard& shard, const std::vector<int>& frames, std::vector<SolverModel::Output>& out)>;

enum class SubjectSource { Rest, GroundTruth, Markers };
/// "rest", "gt", "markers" (the CLI's words); throws omc::Error for others.
SubjectSource subject_source_from_name(const std::string& name);
const char* subject_source_name(SubjectSource s);

struct ShardSubjectOptions {
  SubjectSource source = SubjectSource::GroundTruth;
  CalibrationOptions calibration;   ///< frames, and the Markers problem's options (source is set from `source`)
  const SubjectModel* marker_template = nullptr;  ///< Markers only (not owned)
};

/// Where a shard solver gets its subject. Empty: `calibrate` (shard_subject)
/// on every call. A caller that solves one shard window several times with
/// other marker input (`openmocap compare`'s test conditions) passes one that
/// returns the subject it calibrated before for that window and calls
/// `calibrate` only on a miss: Rest and GroundTruth subjects come from the
/// shard's rest pose and ground truth, not from M1 / visible. (A Markers
/// subject does depend on them.)
using ShardSubjectLookup =
    std::function<SubjectModel(const Shard& shard, const std::function<SubjectModel()>& calibrate)>;

/// A Take of the shard: positions M1 (NaN where not visible), visible, and
/// J_t / J_R / M as ground truth. `name` is its source in errors.
Take take_from_shard(const Shard& shard, const std::string& name = "shard");

/// The shard's subject; `layout` gives the markers' candidate bones (the
/// config's layout, e.g. "cmu41"). Throws omc::Error naming `name`.
SubjectModel shard_subject(const Shard& shard, const std::string& layout, const ShardSubjectOptions& options,
                           const std::string& name = "shard");

/// Per-frame outputs of any sequence solution (frames * J joints, world
/// rotations, frames * K markers) for `frames` (empty: all), valid as above.
void outputs_for_frames(const Shard& shard, const std::vector<Vec3>& joints, const std::vector<Quat>& rotations,
                        const std::vector<Vec3>& markers, const std::vector<int>& frames,
                        std::vector<SolverModel::Output>& out);

/// Counters of the shards a ShardSolver has solved, one JSON object per
/// call appended (method, frames, subject source, seconds, and the method's
/// own: IK flags, hybrid counters, fill rules).
struct ShardLog {
  Json shards = Json::array();
};

/// IK alone (warm start from the previous frame).
ShardSolver ik_shard_solver(const std::string& layout, const ShardSubjectOptions& subject, const IkOptions& ik = {},
                            ShardLog* log = nullptr);
/// The hybrid with `model` (not owned; must outlive the solver); its subject
/// through `lookup` when one is given.
ShardSolver hybrid_shard_solver(const SolverModel& model, const ShardSubjectOptions& subject,
                                const HybridOptions& hybrid = {}, ShardLog* log = nullptr,
                                ShardSubjectLookup lookup = {});

}  // namespace omc
