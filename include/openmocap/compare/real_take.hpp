#pragma once
// A real take against its reference skeleton solve (`openmocap compare
// --real-take TAKE --reference SS.asf:SS_TT.amc`): the paper's Table 3
// real-data column. The take's markers (read_take: the model's layout,
// metres, the file's own axes) are solved by each compare method and the
// joints are scored against the ASF/AMC solve of the same frames (AMC frame
// f = take frame f).
//
// Worlds: the AMC world and the take's world differ (CMU 01_01: -90 deg
// about Z, < 1 cm). The reference is mapped into the take's world by a rigid
// transform estimated from the data: Kabsch of the reference root (Hips)
// track onto the centroid track of the markers riding on the root (layout
// segments starting at the root joint: LFWT/RFWT/LBWT/RBWT in cmu41, frames
// where all of them are seen), then the translation fitted jointly with the
// centroid's constant offset in the root frame (the centroid rides ~1 cm off
// the joint).
//
// Scores, per method, over the model joints with an ASF counterpart (the
// canonical names of skeleton/joint_names.hpp) and the frames with a visible
// marker that the method solved:
//  - JPE (cm), raw: mean |pred - ref|;
//  - offset-free JPE: ASF joint centres are defined differently from our
//    bodies' (systematic cm-scale offsets), so each joint's constant offset
//    (its mean error vector in the reference Hips frame over the scored
//    frames) is removed first; this compares the tracking of the motion;
//  - offset-free JOE (deg), non-leaf mapped joints: each joint's constant
//    rotation offset (the mean of ref^T pred, the bone frames differ) is
//    removed first. There is no raw JOE: the frames are not comparable.
// The offsets are fitted on the frames they are scored on (in-sample), so
// the offset-free figures are a lower bound of what a calibrated offset
// would give on unseen frames.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "openmocap/compare/method_registry.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/rigid.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

/// A take in a model's layout with its reference joints in the take's world.
struct RealTake {
  std::string take_file, reference_file;  ///< reference_file: "ASF:AMC"
  int frames = 0, markers = 0;
  double fps = 120.0;
  std::vector<Vec3f> positions;       ///< frames * K, metres, NaN where hidden
  std::vector<std::uint8_t> visible;  ///< frames * K
  /// Model joints with an ASF counterpart: model index, name, reference index.
  std::vector<int> model_joints;
  std::vector<std::string> joint_names;
  std::vector<int> reference_joints;
  /// Of each mapped joint: the model joint is a leaf (no JOE for it).
  std::vector<std::uint8_t> leaf;
  std::vector<Vec3> ref_positions;  ///< frames * mapped, take's world
  std::vector<Quat> ref_rotations;  ///< frames * mapped, take's world (joint frame to world)
  std::vector<Quat> ref_root;       ///< frames: reference root (Hips) rotation, take's world
  RigidTransform reference_to_take;  ///< AMC world -> take's world
  double alignment_rms_m = 0;        ///< of the centroid fit
  int alignment_frames = 0;          ///< frames with every root marker seen
  Vec3 centroid_offset = Vec3::Zero();  ///< root markers' centroid in the root frame
  std::vector<std::string> missing_joints;  ///< model joints with no ASF counterpart
  std::vector<std::string> unknown_labels;  ///< take labels not in the layout (RBAC-1)
};

struct RealTakeOptions {
  TakeReadOptions read;
  /// Frames [0, N) (0: all; N larger than the take: all).
  int max_frames = 0;
};

/// Solid transform T with c_f ~ T * (hips_f + hips_rot_f * o) over the
/// frames with ok_f (o fitted jointly: the centroid's offset in the root
/// frame). Throws omc::Error when fewer than 3 frames are usable or the
/// hips track does not span a plane (no unique rotation). `rms` and
/// `offset`, when given, receive the residual and o.
RigidTransform align_reference_world(std::span<const Vec3> hips, std::span<const Quat> hips_rot,
                                     std::span<const Vec3> centroid, std::span<const std::uint8_t> ok,
                                     double* rms = nullptr, Vec3* offset = nullptr);

/// From a take (the model's layout) and its reference motion (canonical
/// joint names). `where` names both in errors. Throws omc::Error for a
/// frame-count mismatch, no mappable joint, fewer than 3 root markers in
/// the layout, or too few frames with them all seen.
RealTake make_real_take(const Take& take, const MotionFile& reference, const SolverConfig& config,
                        const std::string& reference_file, const RealTakeOptions& options = {});
/// Reads both files (read_take, read_asf_amc) and calls make_real_take.
/// Throws omc::Error naming the file that cannot be read.
RealTake load_real_take(const std::filesystem::path& take, const std::filesystem::path& asf,
                        const std::filesystem::path& amc, const SolverConfig& config,
                        const RealTakeOptions& options = {});
/// "SS.asf:SS_TT.amc" -> the two paths; throws omc::Error for anything else.
std::pair<std::filesystem::path, std::filesystem::path> parse_reference_spec(const std::string& spec);

/// Accumulates one method's frames (model joint order) and scores them.
class RealTakeScore {
 public:
  explicit RealTakeScore(const RealTake& take) : take_(&take) {}
  /// Frame f of the take, solved: J world positions and rotations.
  void add_frame(int f, std::span<const Vec3> joints, std::span<const Quat> rotations);
  struct Result {
    int frames = 0;
    double jpe_cm = NAN, jpe_offset_free_cm = NAN, joe_offset_free_deg = NAN;
    /// Per mapped joint: |constant offset| (cm) and the rotation offset (deg).
    std::vector<double> offset_cm, rotation_offset_deg;
    Json to_json(const RealTake& take) const;
  };
  Result result() const;

 private:
  const RealTake* take_;
  std::vector<int> frames_;
  std::vector<Vec3> err_root_;  ///< frames * mapped: error in the reference root frame
  std::vector<Quat> rot_res_;   ///< frames * mapped: ref^T pred
};

struct RealTakeCompareOptions {
  std::filesystem::path take, asf, amc;
  std::vector<std::string> solvers;  ///< --solvers entries
  MethodSettings methods;
  RealTakeOptions take_options;
  /// Frames per window handed to a method (0: the whole take in one).
  int window = 0;
  std::string command;
  std::function<void(const std::string&)> log;
};

/// Every method on the take (the registry's, each window a MethodInput
/// without a shard). Methods that need our body's ground truth
/// (MethodKind::needs_ground_truth: ik-gt, hybrid) are skipped with a note;
/// neighbour-fill, given no shard, calibrates its subject from the take's
/// markers (its card asks for ground truth, which a real take lacks). JSON:
/// docs/FORMATS.md "Real-take compare output".
Json run_real_take_comparison(const RealTakeCompareOptions& options);

/// Markdown fragment of run_real_take_comparison's JSON (heading "###").
std::string real_take_markdown(const Json& result);

inline constexpr const char* kRealTakeBegin = "<!-- begin openmocap compare real-take -->";
inline constexpr const char* kRealTakeEnd = "<!-- end openmocap compare real-take -->";
/// `document` with `fragment` between `begin` and `end` (replaced when
/// present, else appended after a blank line). Throws omc::Error when a
/// begin mark has no end mark.
std::string splice_marked(const std::string& document, const std::string& fragment, const std::string& begin,
                          const std::string& end);

}  // namespace omc
