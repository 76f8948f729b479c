#pragma once
// QA report of a solved take (JSON and a self-contained HTML page): gaps,
// filled samples, residuals between observed and reconstructed markers,
// spikes and suspected label swaps, bone-length stability. See
// docs/FORMATS.md "## Real takes: label maps, exports, QA report".
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/types.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

struct QaOptions {
  /// What a marker's reconstruction is: "skeleton" (default: the marker
  /// rigidly attached to the solved joint that explains it best, at its
  /// median offset in that joint's frame; measures how well each observed
  /// marker agrees with the solved skeleton) or "solver" (the solver's
  /// corrected marker output, the one the filled C3D holds).
  std::string reconstruction = "skeleton";
  /// With "skeleton": the layout whose `segments` list the joints a marker
  /// may ride (its anatomical segment); "" or a marker without them: any joint.
  std::string layout;
  /// A visible marker farther than this from its reconstruction is an
  /// outlier: a spike, or half of a swap.
  double spike_m = 0.05;
  /// A swap: two outlying markers a, b of one frame with observed a within
  /// this of reconstructed b and observed b within it of reconstructed a.
  double swap_near_m = 0.03;
  /// Outlier frames closer than this are one range (ranges list first, last).
  int merge_gap_frames = 0;
  /// Ranges listed per marker / pair in the report (the counts are complete).
  int max_ranges = 50;
};

/// The reconstruction of every marker, F*K (QaOptions::reconstruction);
/// `attached` gets each marker's joint (-1: solver output, never visible).
std::vector<Vec3> qa_reconstruction(const Take& take, const TakeSolution& solution,
                                    const std::vector<std::string>& marker_names,
                                    const std::vector<std::string>& joint_names, const QaOptions& options,
                                    std::vector<int>* attached = nullptr);

/// Everything the report shows, as JSON (docs/FORMATS.md): take, labels,
/// markers [{name, gap_percent, gap_frames, gaps, longest_gap_frames,
/// longest_gap_s, filled, filled_ranges, residual_m {median, p95, max, n},
/// spikes [{first, last, frames, max_m}]}], swaps [{a, b, first, last,
/// frames}], bones [{joint, parent, mean_m, std_m, min_m, max_m}], summary.
/// `extra` is merged under "take" (units, up axis, ... of the pipeline).
Json qa_report(const Take& take, const TakeSolution& solution, const std::vector<std::string>& marker_names,
               const std::vector<std::string>& joint_names, const std::vector<int>& parents,
               const QaOptions& options = {}, const Json& extra = Json::object());

/// A self-contained HTML page of a qa_report() (inline CSS and SVG, no
/// scripts, no network).
std::string qa_html(const Json& report);

/// A few lines for the terminal: residual medians, spikes, swaps, bones.
std::string qa_summary(const Json& report);

}  // namespace omc
