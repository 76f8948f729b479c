#pragma once
// Evaluation of a solver model over dataset shards with the Eigen
// SolverModel (no libtorch): JPE (cm), JOE (deg), marker error (cm) over
// occluded and over visible markers, overall, per shard, in the paper's
// sequence occlusion buckets (a sequence is in the 20 % group if more than
// half of its frames have over 20 % of their markers occluded; likewise 15,
// 10, 5 %; each sequence goes to the highest group it qualifies for, the
// rest to "<5%") and in per-frame buckets of the frame's occluded fraction.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/solver/metrics.hpp"
#include "openmocap/solver/solver_model.hpp"

namespace omc {

/// The paper's thresholds (fractions of markers occluded).
inline const std::vector<double> kOcclusionBuckets = {0.05, 0.10, 0.15, 0.20};

/// Index into {"<5%", "5%", "10%", "15%", "20%"}: the highest threshold t
/// such that more than half of the frames have an occluded fraction > t.
int sequence_bucket(const std::vector<double>& frame_occluded_fraction);
/// Index into {"0-5%", "5-10%", "10-15%", "15-20%", ">=20%"} of one frame.
int frame_bucket(double occluded_fraction);
const std::vector<std::string>& sequence_bucket_names();
const std::vector<std::string>& frame_bucket_names();

/// The shard's joints/markers must match the model's names (same order);
/// throws omc::Error naming the first difference.
void check_shard_matches_model(const Shard& shard, const SolverConfig& config, const std::string& name);

/// The ground truth of one frame of `shard`, as the metrics take it: world
/// joints (J_t), world rotations (J_R) and markers (M); the vectors are
/// resized to the shard's joints and markers.
void shard_frame_truth(const Shard& shard, int frame, std::vector<Vec3>& joints, std::vector<Mat3>& rotations,
                       std::vector<Vec3>& markers);

/// The solver's input for `count` frames of `shard`, frame numbers
/// `frames[0..count)`: markers[i * K + k] is M1 where the marker is visible
/// and NaN where it is hidden (the solver never sees a hidden marker's
/// stored position); visible[i * K + k] is the shard's flag. Both vectors
/// are resized to count * K. Throws omc::Error for a frame out of range.
void shard_solver_input(const Shard& shard, const int* frames, int count, std::vector<Vec3f>& markers,
                        std::vector<std::uint8_t>& visible);

/// Solves frames `frames` (all when empty) of `shard` in batches and adds
/// them to `all`; per-frame-bucket accumulators get each frame too when
/// given (size 5). Frames with no usable marker are skipped and counted in
/// `skipped`. Returns the number of frames added.
std::int64_t evaluate_shard_frames(const SolverModel& model, const Shard& shard, const std::vector<int>& frames,
                                   MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                                   std::int64_t* skipped = nullptr, int batch = 256);

/// Any solver of raw frames with SolverModel::solve_batch's contract
/// (markers[f * K + k], NaN or visible 0 = missing; out resized to frames):
/// the learned baselines evaluate through this.
using BatchSolver = std::function<void(const Vec3f* markers, const std::uint8_t* visible, int frames,
                                       std::vector<SolverModel::Output>& out)>;
std::int64_t evaluate_shard_frames(const BatchSolver& solver, const Shard& shard, const std::vector<int>& frames,
                                   MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                                   std::int64_t* skipped = nullptr, int batch = 256);

/// A method that needs a whole shard in time order (IK, hybrid, neighbour
/// fill: baselines/shard_methods.hpp): it writes one output per frame of
/// `frames` (empty: every frame), in that order; `valid` false = skipped.
/// The metrics use the shard's own visibility (occluded = not visible in M1).
using ShardSolver =
    std::function<void(const Shard& shard, const std::vector<int>& frames, std::vector<SolverModel::Output>& out)>;
std::int64_t evaluate_shard_frames(const ShardSolver& solver, const Shard& shard, const std::vector<int>& frames,
                                   MetricsAccumulator& all, std::vector<MetricsAccumulator>* frame_buckets,
                                   std::int64_t* skipped = nullptr);

struct EvalOptions {
  std::string split = "test";     ///< train | val | test | all
  int max_frames_per_shard = 0;   ///< 0: every frame; else evenly spaced frames
  int batch = 256;
  bool progress = true;
  /// The solver model's SolveOptions::mirror_average (test-time mirror
  /// averaging); recorded as "mirror_average" in the result. Solver models
  /// only (a baseline's evaluation refuses it).
  bool mirror_average = false;
  /// SolveOptions::mirror_rotation (the rotation net also on the mirror
  /// image; card: as the model card says); recorded as "mirror_rotation":
  /// whether it ran. on: solver models only.
  MirrorRotation mirror_rotation = MirrorRotation::card;
  /// SolveOptions::segment_refine (the card's segment refinement, when it
  /// has one); recorded as "segment_refine" in the result: whether it ran.
  bool segment_refine = true;
};

/// Every shard of the split in every folder. JSON keys: jpe_cm, joe_deg,
/// marker_occluded_cm, marker_visible_cm, frames, skipped_frames, shards,
/// occluded_fraction, split, seconds, frames_per_second, buckets
/// {"sequence": [{name, sequences, frames, jpe_cm, ...}], "frame": [...]},
/// per_joint [{joint, leaf, jpe_cm, rotation_error_deg}], per_shard [{file, split,
/// bucket, occluded_fraction, frames, jpe_cm, ...}].
/// Throws omc::Error when the split has no shard.
Json evaluate_datasets(const SolverModel& model, const std::vector<std::filesystem::path>& data,
                       const EvalOptions& options);

/// The same for any solver; `config` gives the names and parents it solves for.
Json evaluate_datasets(const SolverConfig& config, const BatchSolver& solver,
                       const std::vector<std::filesystem::path>& data, const EvalOptions& options);
/// The same for a sequence method (frames chosen as above, solved per shard).
Json evaluate_datasets(const SolverConfig& config, const ShardSolver& solver,
                       const std::vector<std::filesystem::path>& data, const EvalOptions& options);

/// A few lines for the terminal from evaluate_datasets' JSON.
std::string evaluation_text(const Json& result);

}  // namespace omc
