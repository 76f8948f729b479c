#pragma once
// Test conditions of `openmocap compare`: what each method is given, derived
// from ONE dataset shard, so that the paper's two test sets (random
// occlusion; ray-traced occlusion) come from the same frames and bodies.
// A shard stores the clean markers M, the ray-tracing mask (ray_occluded)
// and the final mask (visible: rays, then random occlusion, then shift
// noise on M1):
//
//   ray+random  the stored input: M1 where `visible` (what `openmocap eval`
//               scores; the training corruption of the dataset).
//   ray         the ray-traced mask alone: visible = !ray_occluded, clean M
//               plus shift noise redrawn at the dataset's rate (no random
//               occlusion). The paper's CMU-Occlu analogue.
//   random      every ray visible: random occlusion and shift noise at the
//               dataset's rates (capture/corruption.hpp on M). The paper's
//               CMU test-set analogue (Holden's corruption only).
//
// Rates: the manifest's settings.corruption (occlusion_sigma, shift_sigma,
// shift_beta_m, clip_sigmas; 0.1 / 0.1 / 0.1 m / 2 when absent) unless
// overridden. Draws: corrupt_markers with seed
// condition_seed(options.seed, shard file name, condition), the same on
// every platform, independent of the frame window and of the methods.
#include <cstdint>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/dataset/shard.hpp"

namespace omc {

enum class ConditionKind { RayRandom, Ray, Random };

/// "ray+random", "ray", "random".
const char* condition_name(ConditionKind kind);
/// Throws omc::Error("compare: unknown test condition '...' (known: ...)").
ConditionKind parse_condition(const std::string& name);
/// Every condition, in table order.
const std::vector<ConditionKind>& all_conditions();
/// One line for the documents (what the solver sees).
std::string condition_description(ConditionKind kind);

struct ConditionOptions {
  /// Seed of the redrawn corruption (ray, random).
  std::uint64_t seed = 1;
  /// Rates; negative = the dataset's (manifest settings.corruption).
  double occlusion_sigma = -1, shift_sigma = -1, shift_beta_m = -1, clip_sigmas = -1;
};

/// The rates a condition uses for a dataset folder's manifest: the
/// options' where set (>= 0), else the manifest's, else the corruption
/// defaults. JSON {occlusion_sigma, shift_sigma, shift_beta_m, clip_sigmas}.
Json condition_rates(const Json& manifest, const ConditionOptions& options);

/// splitmix64 of seed, fnv1a64 (dataset/manifest.hpp) of the shard's file name and the
/// condition: one independent stream per shard and condition.
std::uint64_t condition_seed(std::uint64_t seed, const std::string& shard_file, ConditionKind kind);

/// The input of one condition for a whole shard (F*K, frame-major).
struct ConditionInput {
  ConditionKind kind = ConditionKind::RayRandom;
  int frames = 0, markers = 0;
  std::vector<Vec3f> positions;       ///< NaN where not visible
  std::vector<std::uint8_t> visible;  ///< 1 observed
  std::uint64_t seed = 0;             ///< 0 for ray+random (stored)
  /// Fraction of the F*K samples hidden.
  double occluded_fraction() const;
  /// Per frame, the fraction of markers hidden.
  double frame_occluded_fraction(int frame) const;
};

/// `rates` from condition_rates. Throws omc::Error naming `shard_file` when
/// the shard's arrays disagree in size or the rates are invalid.
ConditionInput make_condition_input(const Shard& shard, const std::string& shard_file, ConditionKind kind,
                                    const Json& rates, const ConditionOptions& options);

}  // namespace omc
