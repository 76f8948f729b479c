// Occlusion statistics: hand-made masks, merge, JSON, KL, the SVG plot, and
// the real takes against markers/real-gaps/{per_marker,gap_lengths,totals}.tsv.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <sstream>

#include "openmocap/capture/occlusion_stats.hpp"
#include "openmocap/capture/stats_plot.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/npz.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

/// Mask from strings, one per marker, '.' visible and 'x' missing.
std::vector<std::uint8_t> mask(const std::vector<std::string>& rows) {
  const size_t K = rows.size(), F = rows[0].size();
  std::vector<std::uint8_t> v(F * K);
  for (size_t k = 0; k < K; ++k)
    for (size_t f = 0; f < F; ++f) v[f * K + k] = rows[k][f] == '.';
  return v;
}

TEST(OcclusionStats, HandMadeMaskCountsGapsExactly) {
  //                               0123456789
  auto v = mask({"..........",   // A: no gap
                 "xx...x..xx",   // B: runs at both ends: 2, 1, 2
                 "..xxx.....",   // C: one gap of 3
                 "xxxxxxxxxx"}); // D: missing the whole take: one gap of 10
  auto s = compute_stats({"A", "B", "C", "D"}, 10, v.data());
  ASSERT_EQ(s.markers.size(), 4u);
  EXPECT_EQ(s.frames, 10);
  EXPECT_EQ(s.markers[0].missing_frames, 0);
  EXPECT_EQ(s.markers[0].gap_count, 0);
  EXPECT_EQ(s.markers[1].missing_frames, 5);
  EXPECT_EQ(s.markers[1].gap_count, 3);
  EXPECT_EQ(s.markers[1].max_gap_frames, 2);
  EXPECT_DOUBLE_EQ(s.markers[1].occlusion_probability(), 0.5);
  EXPECT_EQ(s.markers[2].gap_count, 1);
  EXPECT_EQ(s.markers[2].max_gap_frames, 3);
  EXPECT_EQ(s.markers[3].gap_count, 1);
  EXPECT_EQ(s.markers[3].max_gap_frames, 10);
  std::map<int, std::int64_t> expected{{1, 1}, {2, 2}, {3, 1}, {10, 1}};
  EXPECT_EQ(s.gap_lengths, expected);
  EXPECT_EQ(s.gap_count(), 5);
  EXPECT_EQ(s.missing_samples(), 18);
  EXPECT_DOUBLE_EQ(s.mean_gap_frames(), 18.0 / 5.0);
  EXPECT_DOUBLE_EQ(s.missing_fraction(), 18.0 / 40.0);
  auto bins = s.binned_gaps();  // 1, 2-5, 6-10, 11-30, 31-120, >120
  EXPECT_EQ(bins, (std::vector<std::int64_t>{1, 3, 1, 0, 0, 0}));
  // A single frame: a missing sample is one gap of length 1.
  std::uint8_t one[2] = {0, 1};
  auto t = compute_stats({"P", "Q"}, 1, one);
  EXPECT_EQ(t.gap_lengths, (std::map<int, std::int64_t>{{1, 1}}));
}

TEST(OcclusionStats, ResidualZeroIsVisibleNotAGap) {
  MarkerSequence seq;
  seq.labels = {"A", "B"};
  seq.frames = 3;
  seq.positions.assign(6, Eigen::Vector3f::Ones());
  seq.visible = {1, 1, 0, 1, 1, 1};
  seq.residual = {0.001f, 0.0f, -1.0f, 0.0f, 0.0f, 0.002f};
  auto s = compute_stats(seq);
  EXPECT_EQ(s.gap_filled_samples, 3);  // three visible samples with residual 0
  EXPECT_EQ(s.missing_samples(), 1);
  EXPECT_EQ(s.markers[1].gap_count, 0);
}

TEST(OcclusionStats, MergeMatchesByNameAndJsonRoundTrips) {
  auto v1 = mask({"x..x", "...."});
  auto v2 = mask({"..xxxx", "x.....", "xx...."});
  auto a = compute_stats({"A", "B"}, 4, v1.data());
  auto b = compute_stats({"B", "A", "C"}, 6, v2.data());
  auto m = merged({a, b});
  ASSERT_EQ(m.marker_names(), (std::vector<std::string>{"A", "B", "C"}));
  EXPECT_EQ(m.frames, 10);
  EXPECT_EQ(m.takes, 2);
  EXPECT_EQ(m.find("A")->frames, 10);
  EXPECT_EQ(m.find("A")->missing_frames, 3);
  EXPECT_EQ(m.find("A")->gap_count, 3);
  EXPECT_EQ(m.find("A")->max_gap_frames, 1);
  EXPECT_EQ(m.find("B")->missing_frames, 4);
  EXPECT_EQ(m.find("B")->max_gap_frames, 4);
  EXPECT_EQ(m.gap_lengths, (std::map<int, std::int64_t>{{1, 3}, {2, 1}, {4, 1}}));
  EXPECT_EQ(m.find("C")->frames, 6);  // only in the second take
  EXPECT_DOUBLE_EQ(m.find("C")->occlusion_probability(), 2.0 / 6.0);

  Json j = to_json(m);
  for (const char* key : {"markers", "occlusion_probability", "gap_histogram", "frames", "mean_gap_frames"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["gap_histogram"]["bins"].size(), 6u);
  EXPECT_EQ(j["gap_histogram"]["bins"][1]["label"], "2-5");
  EXPECT_EQ(j["gap_histogram"]["bins"][5]["label"], ">120");
  EXPECT_TRUE(j["gap_histogram"]["bins"][5]["max"].is_null());
  auto back = from_json(Json::parse(j.dump()));
  EXPECT_EQ(to_json(back), j);
  Json bad = j;
  bad["missing_frames"] = Json::array({1});
  EXPECT_THROW(from_json(bad, "bad.json"), Error);
  bad = j;
  bad["gap_histogram"]["lengths"]["x"] = 3;
  EXPECT_THROW(from_json(bad, "bad.json"), Error);
}

OcclusionStats synthetic(const std::vector<double>& per_marker, const std::map<int, std::int64_t>& gaps,
                         const std::string& prefix = "") {
  OcclusionStats s;
  s.frames = 1000;
  s.takes = 1;
  const char* names[] = {"LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10"};
  for (size_t k = 0; k < per_marker.size(); ++k) {
    MarkerOcclusion m;
    m.name = prefix + names[k];
    m.frames = 1000;
    m.missing_frames = static_cast<std::int64_t>(std::llround(per_marker[k] * 1000));
    m.gap_count = m.missing_frames ? 1 : 0;
    m.max_gap_frames = m.missing_frames;
    s.markers.push_back(m);
  }
  s.gap_lengths = gaps;
  return s;
}

TEST(OcclusionStats, KlDivergenceProperties) {
  auto p = synthetic({0.1, 0.2, 0.0, 0.05}, {{1, 100}, {3, 20}});
  auto q = synthetic({0.3, 0.01, 0.2, 0.05}, {{1, 5}, {40, 30}, {200, 3}});
  auto same = kl_divergence(p, p);
  EXPECT_DOUBLE_EQ(same.markers, 0.0);
  EXPECT_DOUBLE_EQ(same.gaps, 0.0);
  EXPECT_DOUBLE_EQ(same.combined, 0.0);
  EXPECT_EQ(same.matched_markers, 4);
  auto pq = kl_divergence(p, q), qp = kl_divergence(q, p);
  EXPECT_GT(pq.markers, 0.0);
  EXPECT_GT(pq.gaps, 0.0);
  EXPECT_TRUE(std::isfinite(pq.combined) && std::isfinite(qp.combined));
  EXPECT_NE(pq.markers, qp.markers);  // asymmetric
  EXPECT_NE(pq.gaps, qp.gaps);
  EXPECT_NEAR(pq.combined, 0.5 * pq.markers + 0.5 * pq.gaps, 1e-12);
  // Zeros everywhere in one distribution stay finite thanks to smoothing.
  auto zero = synthetic({0, 0, 0, 0}, {});
  auto z1 = kl_divergence(p, zero), z2 = kl_divergence(zero, p);
  EXPECT_TRUE(std::isfinite(z1.combined) && std::isfinite(z2.combined));
  EXPECT_GT(z2.markers, 0.0);
  // A marker missing only in P, a bin empty only in Q: finite, and a smaller
  // epsilon makes the divergence larger.
  auto q0 = synthetic({0.1, 0.2, 0.3, 0.05}, {{1, 100}});
  KlOptions small;
  small.epsilon = 1e-6;
  auto a = kl_divergence(p, q0), b = kl_divergence(p, q0, small);
  EXPECT_TRUE(std::isfinite(b.gaps));
  EXPECT_GT(b.gaps, a.gaps);
  // Hand-computed: two markers, probabilities 0.1 and 0.3 vs 0.2 and 0.2.
  auto h1 = synthetic({0.1, 0.3}, {}), h2 = synthetic({0.2, 0.2}, {});
  KlOptions tiny;
  tiny.epsilon = 1e-12;
  EXPECT_NEAR(kl_divergence(h1, h2, tiny).markers, 0.25 * std::log(0.5) + 0.75 * std::log(1.5), 1e-9);
  // Names matched across a "Subject:" prefix; no shared name -> error.
  auto pref = synthetic({0.1, 0.2, 0.0, 0.05}, {{1, 100}, {3, 20}}, "Subject0005:");
  EXPECT_NEAR(kl_divergence(pref, p).combined, 0.0, 1e-15);
  OcclusionStats other;
  other.markers.push_back({"XYZ", 10, 1, 1, 1});
  EXPECT_THROW(kl_divergence(p, other), Error);
  auto partial = synthetic({0.1, 0.2, 0.0, 0.05, 0.3, 0.2}, {});
  auto pr = kl_divergence(partial, p);
  EXPECT_EQ(pr.matched_markers, 4);
  EXPECT_EQ(pr.unmatched_p, (std::vector<std::string>{"C7", "T10"}));
}

TEST(OcclusionStats, PlotIsAnSvgWithBars) {
  auto p = synthetic({0.1, 0.2, 0.0, 0.05}, {{1, 100}, {3, 20}, {500, 2}});
  auto q = synthetic({0.3, 0.01, 0.2, 0.05}, {{1, 5}});
  std::string svg = stats_svg({{"CMU <random>", &p}, {"SFU", &q}});
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find("CMU &lt;random&gt;"), std::string::npos);
  size_t bars = 0;
  for (size_t pos = svg.find("class=\"bar\""); pos != std::string::npos; pos = svg.find("class=\"bar\"", pos + 1)) ++bars;
  EXPECT_EQ(bars, 2u * 4u + 2u * 6u);  // markers x series + buckets x series
  // Balanced tags: as many "<rect" opens with bodies as "</rect>" closes.
  size_t opens = 0, closes = 0;
  for (size_t pos = svg.find("<g"); pos != std::string::npos; pos = svg.find("<g", pos + 1)) ++opens;
  for (size_t pos = svg.find("</g>"); pos != std::string::npos; pos = svg.find("</g>", pos + 1)) ++closes;
  EXPECT_EQ(opens, closes);
  EXPECT_THROW(stats_svg({}), Error);
}

TEST(OcclusionStats, NpzShardUsesVisibleElseZeroM1) {
  auto dir = test::temp_dir("occ_npz");
  const size_t F = 4, K = 2;
  std::vector<float> m1(F * K * 3, 1.0f);
  for (int a = 0; a < 3; ++a) m1[(1 * K + 0) * 3 + a] = 0, m1[(2 * K + 0) * 3 + a] = 0;  // marker 0 missing 1-2
  NpzArchive z;
  z["M1"] = NpyArray::from_floats({F, K, 3}, m1.data());
  write_npz(dir / "a.npz", z);
  auto s = stats_from_file(dir / "a.npz");
  EXPECT_EQ(s.marker_names(), (std::vector<std::string>{"m0", "m1"}));
  EXPECT_EQ(s.markers[0].missing_frames, 2);
  EXPECT_EQ(s.markers[0].gap_count, 1);
  std::vector<std::uint8_t> vis(F * K, 1);
  vis[3 * K + 1] = 0;  // the visible key wins over M1
  z["visible"] = NpyArray::from_uint8({F, K}, vis.data());
  z["marker_names"] = NpyArray::from_strings({K}, {"LFHD", "RFHD"});
  write_npz(dir / "b.npz", z);
  auto t = stats_from_file(dir / "b.npz");
  EXPECT_EQ(t.marker_names(), (std::vector<std::string>{"LFHD", "RFHD"}));
  EXPECT_EQ(t.markers[0].missing_frames, 0);
  EXPECT_EQ(t.markers[1].missing_frames, 1);
  NpzArchive junk;
  junk["x"] = NpyArray::scalar(1.0f);
  write_npz(dir / "c.npz", junk);
  EXPECT_THROW(stats_from_file(dir / "c.npz"), Error);
  EXPECT_THROW(collect_stats_inputs({dir / "nope.c3d"}), Error);
  write_file_atomic(dir / "x.bvh", "HIERARCHY\n");
  EXPECT_THROW(collect_stats_inputs({dir / "x.bvh"}), Error);
  EXPECT_EQ(collect_stats_inputs({dir}).size(), 3u);
}

// ---- real takes against the independent reader's tables ---------------------

std::vector<std::map<std::string, std::string>> read_tsv(const fs::path& path) {
  std::vector<std::map<std::string, std::string>> rows;
  const std::string text = read_file(path);
  auto lines = split_lines(text);
  auto split = [](std::string_view l) {
    std::vector<std::string> out;
    size_t s = 0;
    for (size_t t; (t = l.find('\t', s)) != std::string_view::npos; s = t + 1) out.emplace_back(l.substr(s, t - s));
    out.emplace_back(l.substr(s));
    return out;
  };
  auto head = split(lines.at(0));
  for (size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].empty()) continue;
    auto cols = split(lines[i]);
    std::map<std::string, std::string> row;
    for (size_t c = 0; c < head.size() && c < cols.size(); ++c) row[head[c]] = cols[c];
    rows.push_back(row);
  }
  return rows;
}

TEST(OcclusionStats, RealTakesMatchPerMarkerTsv) {
  OMC_REQUIRE_DATA();
  const fs::path gaps_dir = test::data_path("markers/real-gaps");
  auto per_marker = read_tsv(gaps_dir / "per_marker.tsv");
  auto totals = read_tsv(gaps_dir / "totals.tsv");
  auto gap_lengths = read_tsv(gaps_dir / "gap_lengths.tsv");
  ASSERT_GT(per_marker.size(), 400u);
  std::map<std::string, OcclusionStats> by_take;
  for (auto& t : totals) by_take[t["take"]] = stats_from_file(test::data_path("markers/" + t["file"]));
  size_t checked = 0;
  for (auto& row : per_marker) {
    SCOPED_TRACE(row["take"] + " " + row["marker"]);
    const auto& s = by_take.at(row["take"]);
    const MarkerOcclusion* m = s.find(row["marker"]);
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->frames, std::stoll(row["frames"]));
    EXPECT_EQ(m->missing_frames, std::stoll(row["missing_frames"]));
    EXPECT_NEAR(m->occlusion_probability(), std::stod(row["missing_fraction"]), 5e-7);
    EXPECT_EQ(m->gap_count, std::stoll(row["gap_count"]));
    EXPECT_NEAR(m->mean_gap_frames(), std::stod(row["mean_gap_frames"]), 5e-4);
    EXPECT_EQ(m->max_gap_frames, std::stoll(row["max_gap_frames"]));
    ++checked;
  }
  EXPECT_EQ(checked, per_marker.size());
  for (auto& t : totals) {
    SCOPED_TRACE(t["take"]);
    const auto& s = by_take.at(t["take"]);
    EXPECT_EQ(static_cast<std::int64_t>(s.markers.size()), std::stoll(t["markers"]));
    EXPECT_EQ(s.missing_samples(), std::stoll(t["missing_samples"]));
    EXPECT_EQ(s.gap_count(), std::stoll(t["gap_count"]));
    EXPECT_EQ(s.gap_filled_samples, std::stoll(t["residual_zero_samples"]));
    auto bins = s.binned_gaps();
    EXPECT_EQ(bins, (std::vector<std::int64_t>{std::stoll(t["gaps_1"]), std::stoll(t["gaps_2_5"]),
                                               std::stoll(t["gaps_6_10"]), std::stoll(t["gaps_11_30"]),
                                               std::stoll(t["gaps_31_120"]), std::stoll(t["gaps_over_120"])}));
  }
  std::map<std::string, std::map<int, std::int64_t>> expected_lengths;
  for (auto& g : gap_lengths) expected_lengths[g["take"]][std::stoi(g["gap_length_frames"])] = std::stoll(g["gap_count"]);
  for (auto& [take, s] : by_take) EXPECT_EQ(s.gap_lengths, expected_lengths[take]) << take;
}

}  // namespace
}  // namespace omc
