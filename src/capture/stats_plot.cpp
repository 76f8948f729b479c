#include "openmocap/capture/stats_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/text.hpp"

namespace omc {

namespace {

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"};

std::string bin_label(const std::vector<int>& lb, size_t i) {
  if (i + 1 == lb.size()) return fmt::format(">{}", lb[i] - 1);
  int hi = lb[i + 1] - 1;
  return hi == lb[i] ? fmt::format("{}", lb[i]) : fmt::format("{}-{}", lb[i], hi);
}

}  // namespace

std::string stats_svg(const std::vector<StatsSeries>& series, const StatsPlotOptions& o) {
  if (series.empty()) throw Error("stats plot: no statistics to draw");
  for (auto& s : series)
    if (!s.stats) throw Error("stats plot: null statistics");
  const int W = std::max(400, o.width), H = std::max(150, o.panel_height);
  const int left = 60, right = 20, top = 40, gap = 90;
  const int plot_w = W - left - right;
  const int total_h = top + H + gap + H + 60;
  const size_t S = series.size();

  // Markers: the first series' order, then names only later series have.
  std::vector<std::string> keys, shown;
  std::map<std::string, size_t> index;
  for (auto& s : series)
    for (auto& m : s.stats->markers) {
      auto key = canonical_marker_name(m.name);
      if (index.emplace(key, keys.size()).second) {
        keys.push_back(key);
        shown.push_back(m.name.substr(m.name.rfind(':') == std::string::npos ? 0 : m.name.rfind(':') + 1));
      }
    }
  std::vector<std::vector<double>> prob(S, std::vector<double>(keys.size(), -1.0));
  double pmax = 0;
  for (size_t si = 0; si < S; ++si)
    for (auto& m : series[si].stats->markers) {
      double p = m.occlusion_probability();
      prob[si][index[canonical_marker_name(m.name)]] = p;
      pmax = std::max(pmax, p);
    }
  const double ymax = pmax > 0 ? std::min(1.0, std::ceil(pmax * 10.0) / 10.0) : 0.1;

  std::string svg;
  svg += fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"sans-serif\" font-size=\"11\">\n",
      W, total_h, W, total_h);
  svg += fmt::format("<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>\n", W, total_h);
  svg += fmt::format("<text x=\"{}\" y=\"18\" font-size=\"15\" text-anchor=\"middle\">{}</text>\n", W / 2, xml_escape(o.title));
  // Legend.
  for (size_t si = 0; si < S; ++si) {
    int x = left + static_cast<int>(si) * 220;
    svg += fmt::format("<rect x=\"{}\" y=\"24\" width=\"10\" height=\"10\" fill=\"{}\"/>", x, kColours[si % 6]);
    svg += fmt::format("<text x=\"{}\" y=\"33\">{}</text>\n", x + 14, xml_escape(series[si].label));
  }

  // (a) per-marker occlusion probability.
  const int y0 = top + H;  // baseline
  svg += fmt::format("<g class=\"marker-occlusion\">\n<text x=\"{}\" y=\"{}\" font-size=\"13\">(a) Marker occlusion probability</text>\n",
                     left, top + 12);
  for (int t = 0; t <= 5; ++t) {
    double v = ymax * t / 5.0;
    double y = y0 - (H - 20) * v / ymax;
    svg += fmt::format("<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" stroke=\"#ddd\"/>", left, y, left + plot_w, y);
    svg += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{:.2f}</text>\n", left - 4, y + 4, v);
  }
  const double slot = keys.empty() ? plot_w : double(plot_w) / keys.size();
  const double bw = std::max(0.5, slot * 0.8 / S);
  for (size_t k = 0; k < keys.size(); ++k) {
    for (size_t si = 0; si < S; ++si) {
      double p = prob[si][k];
      if (p < 0) continue;
      double h = (H - 20) * p / ymax;
      double x = left + k * slot + slot * 0.1 + si * bw;
      svg += fmt::format("<rect class=\"bar\" x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"{}\">"
                         "<title>{} {}: {:.4f}</title></rect>\n",
                         x, y0 - h, bw, h, kColours[si % 6], xml_escape(series[si].label), xml_escape(shown[k]), p);
    }
    double cx = left + (k + 0.5) * slot;
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{}\" font-size=\"8\" text-anchor=\"end\" transform=\"rotate(-90 {:.1f} {})\">{}</text>\n",
                       cx + 3, y0 + 4, cx + 3, y0 + 4, xml_escape(shown[k]));
  }
  svg += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n</g>\n", left, y0, left + plot_w, y0);

  // (b) gap lengths, log10 count axis.
  const int t2 = y0 + gap, y1 = t2 + H;
  const auto& lb = o.gap_bins;
  std::vector<std::vector<std::int64_t>> counts;
  std::int64_t cmax = 1;
  for (auto& s : series) {
    counts.push_back(s.stats->binned_gaps(lb));
    for (auto c : counts.back()) cmax = std::max(cmax, c);
  }
  const int decades = std::max(1, static_cast<int>(std::ceil(std::log10(static_cast<double>(cmax) + 1e-9))));
  svg += fmt::format("<g class=\"gap-histogram\">\n<text x=\"{}\" y=\"{}\" font-size=\"13\">(b) Gap length (frames), gap count on a log scale</text>\n",
                     left, t2 + 12);
  auto ylog = [&](double c) { return y1 - (H - 20) * std::log10(std::max(1.0, c)) / decades; };
  for (int d = 0; d <= decades; ++d) {
    double y = ylog(std::pow(10.0, d));
    svg += fmt::format("<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" stroke=\"#ddd\"/>", left, y, left + plot_w, y);
    svg += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">1e{}</text>\n", left - 4, y + 4, d);
  }
  const double bslot = double(plot_w) / lb.size();
  const double gbw = bslot * 0.8 / S;
  for (size_t b = 0; b < lb.size(); ++b) {
    for (size_t si = 0; si < S; ++si) {
      double c = static_cast<double>(counts[si][b]);
      double y = ylog(c);
      double x = left + b * bslot + bslot * 0.1 + si * gbw;
      svg += fmt::format("<rect class=\"bar\" x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" fill=\"{}\">"
                         "<title>{} {} frames: {} gaps</title></rect>\n",
                         x, y, gbw, y1 - y, kColours[si % 6], xml_escape(series[si].label), bin_label(lb, b), counts[si][b]);
    }
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", left + (b + 0.5) * bslot, y1 + 16,
                       xml_escape(bin_label(lb, b)));
  }
  svg += fmt::format("<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n</g>\n", left, y1, left + plot_w, y1);
  svg += "</svg>\n";
  return svg;
}

void write_stats_svg(const std::filesystem::path& path, const std::vector<StatsSeries>& series,
                     const StatsPlotOptions& options) {
  write_file_atomic(path, stats_svg(series, options));
}

}  // namespace omc
