// A small self-contained SVG line plot.
#include "openmocap/compare/svg_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/text.hpp"

namespace omc {
namespace {

// Colour-blind-friendly palette (Okabe-Ito), then greys.
const char* colour(size_t i) {
  static const char* c[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00",
                            "#56B4E9", "#F0E442", "#000000", "#777777", "#BBBBBB"};
  return c[i % (sizeof(c) / sizeof(c[0]))];
}

std::string tick_label(double v, double step) {
  return step >= 1 ? fmt::format("{:.0f}", v) : step >= 0.1 ? fmt::format("{:.1f}", v) : fmt::format("{:.2f}", v);
}

}  // namespace

std::vector<double> nice_ticks(double max) {
  if (!(max > 0) || !std::isfinite(max)) max = 1;
  const double raw = max / 5;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (int i = 0; i == 0 || t.back() < max - 1e-12 * max; ++i) t.push_back(i * step);
  return t;
}

std::string render_svg(const LinePlot& p) {
  const int nx = static_cast<int>(p.x_labels.size());
  for (const auto& panel : p.panels)
    for (const auto& s : panel.series)
      if (static_cast<int>(s.y.size()) != nx)
        throw Error(fmt::format("svg plot: series '{}' has {} values for {} x labels", s.name, s.y.size(), nx));
  const int ml = 60, mr = 20, mt = 50, mb = 55;  // margins of a panel
  const int pw = p.panel_width, ph = p.panel_height;
  const int np = std::max<int>(1, static_cast<int>(p.panels.size()));
  size_t n_series = 0;
  for (const auto& panel : p.panels) n_series = std::max(n_series, panel.series.size());
  const int legend_h = 20 * static_cast<int>(n_series) + 20;
  const int W = np * (ml + pw + mr), H = mt + ph + mb + legend_h;
  std::string o = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  o += fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n",
      W, H, W, H);
  o += fmt::format("<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>\n", W, H);
  o += fmt::format("<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n", W / 2, xml_escape(p.title));
  for (int pi = 0; pi < static_cast<int>(p.panels.size()); ++pi) {
    const PlotPanel& panel = p.panels[pi];
    const int x0 = pi * (ml + pw + mr) + ml, y0 = mt;
    double ymax = 0;
    for (const auto& s : panel.series)
      for (double v : s.y)
        if (std::isfinite(v)) ymax = std::max(ymax, v);
    const auto ticks = nice_ticks(ymax * 1.05);
    const double top = ticks.back();
    const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : 1;
    auto X = [&](int i) { return x0 + (nx <= 1 ? pw / 2.0 : pw * (0.5 + i) / nx); };
    auto Y = [&](double v) { return y0 + ph - ph * v / top; };
    o += fmt::format("<g id=\"{}\" class=\"panel\">\n", xml_escape(panel.id));
    o += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"13\">{}</text>\n", x0 + pw / 2,
                     y0 - 10, xml_escape(panel.title));
    for (double t : ticks) {
      o += fmt::format("<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" stroke=\"#e0e0e0\"/>\n", x0, Y(t),
                       x0 + pw, Y(t));
      o += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{}</text>\n", x0 - 6, Y(t) + 4,
                       tick_label(t, step));
    }
    o += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n", x0, y0 + ph, x0 + pw,
                     y0 + ph);
    o += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n", x0, y0, x0, y0 + ph);
    for (int i = 0; i < nx; ++i)
      o += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", X(i), y0 + ph + 18,
                       xml_escape(p.x_labels[i]));
    o += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", x0 + pw / 2, y0 + ph + 40,
                     xml_escape(p.x_label));
    o += fmt::format("<text transform=\"translate({},{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n", x0 - 45,
                     y0 + ph / 2, xml_escape(panel.y_label));
    for (size_t si = 0; si < panel.series.size(); ++si) {
      const PlotSeries& s = panel.series[si];
      std::string pts;
      for (int i = 0; i < nx; ++i)
        if (std::isfinite(s.y[i])) pts += fmt::format("{}{:.1f},{:.1f}", pts.empty() ? "" : " ", X(i), Y(s.y[i]));
      o += fmt::format(
          "<polyline class=\"series\" data-series=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\" "
          "points=\"{}\"/>\n",
          xml_escape(s.name), colour(si), pts);
      for (int i = 0; i < nx; ++i)
        if (std::isfinite(s.y[i]))
          o += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"><title>{}: {:.3f}</title></circle>\n",
                           X(i), Y(s.y[i]), colour(si), xml_escape(s.name), s.y[i]);
    }
    o += "</g>\n";
  }
  // Legend (series of the first panel; the panels share their series).
  if (!p.panels.empty()) {
    o += "<g id=\"legend\">\n";
    const int ly = mt + ph + mb;
    for (size_t si = 0; si < p.panels.front().series.size(); ++si) {
      const int y = ly + 20 * static_cast<int>(si);
      o += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"2\"/>\n", ml, y,
                       ml + 30, y, colour(si));
      o += fmt::format("<text x=\"{}\" y=\"{}\">{}</text>\n", ml + 38, y + 4, xml_escape(p.panels.front().series[si].name));
    }
    o += "</g>\n";
  }
  o += "</svg>\n";
  return o;
}

}  // namespace omc
