// The SVG line plot parses as XML, has one polyline per series and panel,
// leaves NaN out, escapes names, and maps values onto the axis.
#include "openmocap/compare/svg_plot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "openmocap/core/error.hpp"
#include "xml_check.hpp"

namespace omc {
namespace {

LinePlot two_panel_plot() {
  LinePlot p;
  p.title = "Error & occlusion <test>";
  p.x_label = "occluded";
  p.x_labels = {"0-5%", "5-10%", "10-15%", "15-20%", ">=20%"};
  PlotPanel a{"jpe", "JPE", "cm", {}}, b{"joe", "JOE", "deg", {}};
  a.series = {{"openmocap", {1, 1.5, 2, 2.5, 3}}, {"ik<gt>", {2, NAN, 3, 4, 10}}, {"empty", {NAN, NAN, NAN, NAN, NAN}}};
  b.series = {{"openmocap", {10, 11, 12, 13, 14}}, {"ik<gt>", {20, 21, NAN, 23, 24}}, {"empty", {NAN, NAN, NAN, NAN, NAN}}};
  p.panels = {a, b};
  return p;
}

std::vector<std::pair<double, double>> points(const std::string& s) {
  std::vector<std::pair<double, double>> out;
  std::istringstream in(s);
  std::string tok;
  while (in >> tok) {
    const auto c = tok.find(',');
    out.emplace_back(std::stod(tok.substr(0, c)), std::stod(tok.substr(c + 1)));
  }
  return out;
}

TEST(SvgPlot, WellFormedWithOnePolylinePerSeriesAndPanel) {
  const std::string svg = render_svg(two_panel_plot());
  auto root = test::XmlReader(svg).parse();
  EXPECT_EQ(root->name, "svg");
  ASSERT_NE(root->attribute("xmlns"), nullptr);
  for (const char* id : {"jpe", "joe"}) {
    const test::XmlElement* panel = nullptr;
    for (const auto& c : root->children)
      if (c->attribute("id") && *c->attribute("id") == id) panel = c.get();
    ASSERT_NE(panel, nullptr) << id;
    std::vector<const test::XmlElement*> lines;
    panel->find_all("polyline", lines);
    ASSERT_EQ(lines.size(), 3u) << id;
    EXPECT_EQ(*lines[0]->attribute("data-series"), "openmocap");
    EXPECT_EQ(*lines[1]->attribute("data-series"), "ik<gt>");  // escaped in the file, unescaped here
    // NaN values are left out; an all-NaN series is an empty polyline.
    EXPECT_EQ(points(*lines[0]->attribute("points")).size(), 5u);
    EXPECT_EQ(points(*lines[1]->attribute("points")).size(), 4u);
    EXPECT_TRUE(points(*lines[2]->attribute("points")).empty());
  }
  EXPECT_NE(svg.find("ik&lt;gt&gt;"), std::string::npos);
  EXPECT_NE(svg.find("Error &amp; occlusion &lt;test&gt;"), std::string::npos);
}

TEST(SvgPlot, ValuesMapLinearlyOntoTheAxis) {
  const std::string svg = render_svg(two_panel_plot());
  auto root = test::XmlReader(svg).parse();
  std::vector<const test::XmlElement*> lines;
  root->find_all("polyline", lines);
  const auto p = points(*lines[0]->attribute("points"));  // 1, 1.5, 2, 2.5, 3 cm
  ASSERT_EQ(p.size(), 5u);
  // Equal x steps, equal y steps (SVG y grows downwards), increasing values go up.
  for (size_t i = 2; i < p.size(); ++i) {
    EXPECT_NEAR(p[i].first - p[i - 1].first, p[1].first - p[0].first, 0.11);
    EXPECT_NEAR(p[i].second - p[i - 1].second, p[1].second - p[0].second, 0.11);
  }
  EXPECT_LT(p[4].second, p[0].second);
}

TEST(SvgPlot, NiceTicksAndBadSeries) {
  auto t = nice_ticks(10.5);
  EXPECT_EQ(t.front(), 0.0);
  EXPECT_GE(t.back(), 10.5);
  EXPECT_GE(t.size(), 4u);
  EXPECT_LE(t.size(), 8u);
  t = nice_ticks(0.37);
  EXPECT_GE(t.back(), 0.37);
  EXPECT_LE(t.size(), 8u);
  EXPECT_EQ(nice_ticks(NAN).back(), 1.0);
  LinePlot p = two_panel_plot();
  p.panels[0].series[0].y.pop_back();
  EXPECT_THROW(render_svg(p), Error);
}

TEST(SvgPlot, TheTestReaderRefusesBrokenXml) {
  EXPECT_THROW(test::XmlReader("<a><b></a>").parse(), std::runtime_error);
  EXPECT_THROW(test::XmlReader("<a x=1/>").parse(), std::runtime_error);
  EXPECT_THROW(test::XmlReader("<a>&bogus;</a>").parse(), std::runtime_error);
  EXPECT_THROW(test::XmlReader("<a/><b/>").parse(), std::runtime_error);
  EXPECT_NO_THROW(test::XmlReader("<?xml version=\"1.0\"?><!-- c --><a k='v'>t &amp; u<b/></a>").parse());
}

}  // namespace
}  // namespace omc
