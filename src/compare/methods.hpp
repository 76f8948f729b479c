#pragma once
// Factories of the registry's entries (method_registry.cpp lists them).
// Internal to the compare module.
#include <filesystem>
#include <memory>
#include <string>
#include <tuple>

#include "openmocap/baselines/calibration.hpp"
#include "openmocap/compare/method_registry.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc::compare_detail {

/// One window of one shard: the key of calibrations that do not depend on
/// the test condition (from the ground truth or the rest pose), so that the
/// conditions of a window after the first reuse them.
using WindowKey = std::tuple<std::string, int, int>;
inline WindowKey window_key(const MethodInput& in) { return {in.shard_file, in.first_frame, in.frames}; }

/// The window's input markers as a Take, nothing else (no ground truth, even
/// when `in` has a shard): what a marker calibration of a real take or of a
/// test condition sees. source = in.shard_file.
Take take_from_input(const MethodInput& in);

/// The window [0, frames) of in.shard with `in`'s markers as its input
/// (M1 / visible; (0,0,0) where hidden, the shard convention) and its ground
/// truth kept; throws omc::Error without a shard or for a window that does
/// not start at frame 0.
Shard condition_shard(const MethodInput& in);

/// The model folder of an entry: its ARG, else settings.default_model (else
/// models/default) when `default_allowed`; throws omc::Error naming the
/// folder when it has no model.json.
std::filesystem::path model_folder(const MethodSpec& spec, const MethodSettings& settings, bool default_allowed);

/// A learned model folder whose card's arch must be `arch`.
std::unique_ptr<CompareMethod> make_learned(const std::string& arch, const MethodSpec& spec,
                                            const MethodSettings& settings);

/// Ceres IK on the subject calibrated per window from `source`; the
/// template subject is the model card of the entry's folder.
std::unique_ptr<CompareMethod> make_ik(CalibrationOptions::Source source, const MethodSpec& spec,
                                       const MethodSettings& settings);

/// The hybrid (baselines/hybrid.hpp): the solver model of the entry's
/// folder seeds and fills the IK on the subject calibrated from the
/// window's ground truth (shard_methods.hpp hybrid_shard_solver).
std::unique_ptr<CompareMethod> make_hybrid(const MethodSpec& spec, const MethodSettings& settings);

/// Neighbour fill + its network (baselines/neighbour_fill_net.hpp), a
/// model folder of arch "neighbour-fill" with its card's fill options. With
/// a shard the subject is the card's (once per window); without one (a real
/// take) it is calibrated in prepare from the window's input markers
/// (settings' calib_frames / calib_solve_frames, template: the card).
std::unique_ptr<CompareMethod> make_neighbour_fill(const MethodSpec& spec, const MethodSettings& settings);

}  // namespace omc::compare_detail
