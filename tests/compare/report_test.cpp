// Markdown tables and the Fig. 8 plot from a comparison result, and the
// splice of the fragment into a larger document.
#include "openmocap/compare/report.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "markdown_rows.hpp"

namespace omc {
namespace {

Json method(const std::string& label, const std::string& group, double jpe, double joe) {
  Json m{{"label", label}, {"kind", label}, {"arg", ""}, {"group", group}, {"description", label + " method"},
         {"frames_per_second", 100.0 * jpe}, {"frames_solved", 60}, {"solve_seconds", 0.5}, {"setup_seconds", 0.0},
         {"load_seconds", 0.1}};
  for (const char* c : {"ray+random", "random"}) {
    const double f = std::string(c) == "random" ? 0.5 : 1.0;
    Json buckets = Json::array();
    for (int b = 0; b < 5; ++b)
      buckets.push_back(Json{{"name", "b" + std::to_string(b)},
                             {"frames", b == 4 ? 0 : 7},
                             {"jpe_cm", b == 4 ? Json() : Json(jpe * f + b)},
                             {"joe_deg", b == 4 ? Json() : Json(joe * f + b)}});
    m["conditions"][c] = Json{{"jpe_cm", jpe * f}, {"joe_deg", joe * f}, {"frames", 30}, {"invalid_frames", 0},
                              {"buckets", buckets}};
  }
  return m;
}

Json result() {
  Json r{{"command", "openmocap compare --data d --out x.md"},
         {"split", "test"},
         {"datasets", Json::array({Json{{"dir", "/d"}, {"seed", 5}, {"split_seed", 0}, {"layout", "cmu41"},
                                        {"rig", "sparse4"},
                                        {"rates", {{"occlusion_sigma", 0.1}, {"shift_sigma", 0.1},
                                                   {"shift_beta_m", 0.1}}}}})},
         {"selection", {{"split_shards", 3}, {"max_shards", 2}, {"max_frames", 30},
                        {"shards", Json::array({Json{{"file", "a.npz"}, {"window", {0, 30}}},
                                                Json{{"file", "b.npz"}, {"window", {0, 30}}}})}}},
         {"condition_options", {{"seed", 7}, {"seed_rule", "rule"}}},
         {"conditions", Json::array({Json{{"name", "ray+random"}, {"description", "stored"}, {"frames", 60},
                                          {"excluded_frames", 0}, {"occluded_fraction", 0.117}},
                                     Json{{"name", "random"}, {"description", "redrawn"}, {"frames", 60},
                                          {"excluded_frames", 1}, {"occluded_fraction", 0.078}}})},
         {"figure_condition", "ray+random"},
         {"bucket_names", {"b0", "b1", "b2", "b3", "b4"}},
         {"machine", {{"description", "test CPU, 2 logical cores"}, {"threads", 1}}}};
  r["methods"] = Json::array({method("openmocap", "reference", 2.2, 14.4), method("denoiser", "", 4.5, 15.5),
                              method("no-chain", "ablation", 18.83, 45.39)});
  return r;
}


TEST(Report, TableOneHasEveryNonAblationRowTableTwoTheAblations) {
  const std::string md = comparison_markdown(result(), ReportOptions{"x.occlusion.svg", 3});
  EXPECT_EQ(md.rfind("### ", 0), 0u);
  EXPECT_EQ(test::table_rows_after(md, "**Table 1 analogue**"), (std::vector<std::string>{"openmocap", "denoiser"}));
  EXPECT_EQ(test::table_rows_after(md, "**Table 2 analogue"), (std::vector<std::string>{"openmocap", "no-chain"}));
  EXPECT_EQ(test::table_rows_after(md, "**Fig. 8 analogue**"),
            (std::vector<std::string>{"openmocap", "denoiser", "no-chain", "frames"}));
  EXPECT_EQ(test::table_rows_after(md, "**Solve speed**"), (std::vector<std::string>{"openmocap", "denoiser", "no-chain"}));
  // The numbers, the empty bucket, the split / seeds / command.
  EXPECT_NE(md.find("| openmocap | 2.20 | 14.40 | 1.10 | 7.20 | 220 |"), std::string::npos) << md;
  EXPECT_NE(md.find("n/a / n/a"), std::string::npos);
  EXPECT_NE(md.find("openmocap compare --data d --out x.md"), std::string::npos);
  EXPECT_NE(md.find("`--seed 7`"), std::string::npos);
  EXPECT_NE(md.find("2 of its 3 shards"), std::string::npos) << md;
  EXPECT_NE(md.find("frames [0, 30)"), std::string::npos);
  EXPECT_NE(md.find("![JPE and JOE against occlusion ratio](x.occlusion.svg)"), std::string::npos);
  EXPECT_NE(md.find("test CPU, 2 logical cores"), std::string::npos);
  EXPECT_NE(md.find("`a.npz` `b.npz`"), std::string::npos);
}

TEST(Report, NoAblationSaysSo) {
  Json r = result();
  r["methods"].erase(2);
  const std::string md = comparison_markdown(r);
  EXPECT_NE(md.find("no ablation method"), std::string::npos);
  EXPECT_EQ(md.find("!["), std::string::npos);  // no svg link asked for
}

TEST(Report, OcclusionPlotHasTwoPanelsOneSeriesPerMethod) {
  const LinePlot p = occlusion_plot(result());
  ASSERT_EQ(p.panels.size(), 2u);
  EXPECT_EQ(p.x_labels.size(), 5u);
  for (const auto& panel : p.panels) {
    ASSERT_EQ(panel.series.size(), 3u);
    EXPECT_EQ(panel.series[1].name, "denoiser");
    EXPECT_TRUE(std::isnan(panel.series[0].y[4]));
  }
  EXPECT_DOUBLE_EQ(p.panels[0].series[1].y[2], 4.5 + 2);
  EXPECT_DOUBLE_EQ(p.panels[1].series[1].y[2], 15.5 + 2);
}

TEST(Report, SpliceReplacesItsOwnSectionOrAppends) {
  const std::string a = splice_fragment("", "one\n");
  EXPECT_EQ(a, std::string(kCompareBegin) + "\none\n" + kCompareEnd + "\n");
  const std::string doc = "# Results\n\nkeep me\n";
  const std::string b = splice_fragment(doc, "one\n");
  EXPECT_EQ(b.rfind(doc, 0), 0u);
  const std::string c = splice_fragment(b + "\n## After\n", "two");
  EXPECT_NE(c.find("keep me"), std::string::npos);
  EXPECT_NE(c.find("two\n"), std::string::npos);
  EXPECT_EQ(c.find("one"), std::string::npos);
  EXPECT_NE(c.find("## After"), std::string::npos);
  EXPECT_THROW(splice_fragment(std::string("x\n") + kCompareBegin + "\nno end\n", "y"), Error);
}

}  // namespace
}  // namespace omc
