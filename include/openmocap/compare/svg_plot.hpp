#pragma once
// A small self-contained SVG line plot (no dependency): panels side by
// side, categorical x axis, linear y axis from 0 with "nice" ticks, one
// <polyline> per series and panel (class "series", data-series = its name),
// points as <circle>s, a shared legend. NaN values are left out of their
// polyline (a series with no finite value gets an empty polyline, so every
// series appears once per panel).
#include <string>
#include <vector>

namespace omc {

struct PlotSeries {
  std::string name;
  std::vector<double> y;  ///< one per x label; NaN = no point
};

struct PlotPanel {
  std::string id;  ///< XML id of the panel's <g>
  std::string title, y_label;
  std::vector<PlotSeries> series;
};

struct LinePlot {
  std::string title, x_label;
  std::vector<std::string> x_labels;
  std::vector<PlotPanel> panels;
  int panel_width = 420, panel_height = 300;
};

/// The SVG document (UTF-8, with an XML declaration). Text is XML-escaped.
/// Throws omc::Error when a series' length differs from x_labels.
std::string render_svg(const LinePlot& plot);

/// Tick values from 0 to at least `max` (steps of 1, 2 or 5 x 10^n; 5-8 ticks).
std::vector<double> nice_ticks(double max);

}  // namespace omc
