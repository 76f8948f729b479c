#pragma once
// A hand-written SVG of occlusion statistics, like the paper's Fig. 3 / 5:
// (a) a bar chart of the per-marker occlusion probability, (b) a histogram of
// gap lengths over the fixed buckets (1, 2-5, 6-10, 11-30, 31-120, >120
// frames) on a log10 count axis. Several statistics (e.g. a synthetic set and
// SFU) are drawn as grouped bars, one colour each, markers matched by
// canonical name (canonical_marker_name) in the order of the first series.
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/capture/occlusion_stats.hpp"

namespace omc {

struct StatsSeries {
  std::string label;  ///< legend text
  const OcclusionStats* stats = nullptr;
};

struct StatsPlotOptions {
  std::string title = "Marker occlusion";
  int width = 1100;          ///< pixels
  int panel_height = 300;    ///< height of each of the two panels
  std::vector<int> gap_bins = kDefaultGapBinLowerBounds;
};

/// The SVG document (UTF-8 text). Throws omc::Error when `series` is empty
/// or holds a null pointer.
std::string stats_svg(const std::vector<StatsSeries>& series, const StatsPlotOptions& options = {});
/// stats_svg written atomically to `path`.
void write_stats_svg(const std::filesystem::path& path, const std::vector<StatsSeries>& series,
                     const StatsPlotOptions& options = {});

}  // namespace omc
