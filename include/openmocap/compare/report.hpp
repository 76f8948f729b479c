#pragma once
// Tables and figure of a comparison run (comparison.hpp's JSON) for the
// documents: a markdown fragment (the paper's Table 1 and Table 2 analogues,
// the Fig. 8 analogue with its numbers, solve speed, and the test split,
// seeds and command line) and the Fig. 8 plot.
#include <string>

#include "openmocap/compare/svg_plot.hpp"
#include "openmocap/core/json.hpp"

namespace omc {

struct ReportOptions {
  /// File name of the SVG as the markdown links it (relative to the
  /// markdown; empty: no image link).
  std::string svg_link;
  /// Heading level of the fragment's title (3 = "###").
  int heading_level = 3;
};

/// The markdown fragment. Numbers: 2 decimals (JPE cm, JOE deg), "n/a"
/// where a method scored no frame.
std::string comparison_markdown(const Json& result, const ReportOptions& options = {});

/// Fig. 8 analogue: two panels (JPE cm, JOE deg) against the per-frame
/// occlusion buckets of result["figure_condition"], one series per method.
LinePlot occlusion_plot(const Json& result);

}  // namespace omc

namespace omc {

/// Marks around the fragment inside a larger document.
inline constexpr const char* kCompareBegin = "<!-- begin openmocap compare -->";
inline constexpr const char* kCompareEnd = "<!-- end openmocap compare -->";

/// `document` with `fragment` between kCompareBegin and kCompareEnd: the
/// marked part replaced when the marks are there, else appended at the end
/// (a blank line before), so that `--out docs/RESULTS.md` updates its own
/// section only. Throws omc::Error when a begin mark has no end mark.
std::string splice_fragment(const std::string& document, const std::string& fragment);

}  // namespace omc
