// QA report of a solved take (qa_report.hpp).
#include "openmocap/take/qa_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/markers/marker_layout.hpp"

namespace omc {

namespace {

double r6(double v) { return std::isfinite(v) ? std::round(v * 1e6) / 1e6 : 0.0; }

double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return NAN;
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1) + 0.5)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

struct Range {
  int first = 0, last = 0, frames = 0;
  double max_m = 0;
};

// Frames (sorted) -> ranges; frames at most merge_gap + 1 apart join.
std::vector<Range> ranges_of(const std::vector<std::pair<int, double>>& hits, int merge_gap) {
  std::vector<Range> out;
  for (const auto& [f, d] : hits) {
    if (!out.empty() && f - out.back().last <= merge_gap + 1) {
      out.back().last = f;
      ++out.back().frames;
      out.back().max_m = std::max(out.back().max_m, d);
    } else {
      out.push_back({f, f, 1, d});
    }
  }
  return out;
}

Json ranges_json(const std::vector<Range>& rs, int max_ranges, double fps, bool with_max) {
  Json a = Json::array();
  for (size_t i = 0; i < rs.size() && static_cast<int>(i) < max_ranges; ++i) {
    Json r = {{"first", rs[i].first}, {"last", rs[i].last}, {"frames", rs[i].frames},
              {"start_s", r6(rs[i].first / fps)}};
    if (with_max) r["max_m"] = r6(rs[i].max_m);
    a.push_back(r);
  }
  return a;
}

std::string mm(const Json& v) { return v.is_number() ? fmt::format("{:.1f}", v.get<double>() * 1000.0) : "-"; }

Vec3 median3(std::vector<Vec3>& v) {
  Vec3 m;
  std::vector<double> c(v.size());
  for (int a = 0; a < 3; ++a) {
    for (size_t i = 0; i < v.size(); ++i) c[i] = v[i][a];
    m[a] = quantile(c, 0.5);
  }
  return m;
}

}  // namespace

std::vector<Vec3> qa_reconstruction(const Take& t, const TakeSolution& s, const std::vector<std::string>& marker_names,
                                    const std::vector<std::string>& joint_names, const QaOptions& o,
                                    std::vector<int>* attached) {
  const int F = t.frames, K = t.markers, J = s.joints;
  std::vector<Vec3> rec = s.marker_positions;
  if (attached) attached->assign(K, -1);
  if (o.reconstruction == "solver") return rec;
  if (o.reconstruction != "skeleton")
    throw Error("QA reconstruction must be skeleton or solver (got '" + o.reconstruction + "')");
  auto local = [&](int f, int j, int k) {
    const size_t jj = static_cast<size_t>(f) * J + j;
    return Vec3(s.joint_rotations[jj].conjugate() *
                (t.positions[static_cast<size_t>(f) * K + k].cast<double>() - s.joint_positions[jj]));
  };
  // Candidate joints per marker: its layout segments (by the joint names of
  // the solution's skeleton), else every joint.
  std::vector<std::vector<int>> cand(K);
  if (!o.layout.empty() && static_cast<int>(joint_names.size()) == J) {
    try {
      const MarkerLayout L = MarkerLayout::builtin(o.layout);
      for (int k = 0; k < K && k < static_cast<int>(marker_names.size()); ++k)
        if (auto i = L.find(marker_names[k]))
          for (const auto& seg : L.marker(*i).segments) {
            auto it = std::find(joint_names.begin(), joint_names.end(), seg);
            if (it != joint_names.end()) cand[k].push_back(static_cast<int>(it - joint_names.begin()));
          }
    } catch (const Error&) {
    }
  }
  std::vector<Vec3> offs;
  std::vector<double> dev;
  for (int k = 0; k < K; ++k) {
    if (cand[k].empty())
      for (int j = 0; j < J; ++j) cand[k].push_back(j);
    std::vector<int> frames;
    for (int f = 0; f < F; ++f)
      if (s.valid[f] && t.visible[static_cast<size_t>(f) * K + k]) frames.push_back(f);
    if (frames.empty()) continue;
    // Choose the joint on a subsample; the marker rides the joint whose frame
    // keeps it most still (median distance from its median offset).
    std::vector<int> sub;
    const size_t step = std::max<size_t>(1, frames.size() / 300);
    for (size_t i = 0; i < frames.size(); i += step) sub.push_back(frames[i]);
    int best = 0;
    double best_dev = INFINITY;
    for (int j : cand[k]) {
      offs.clear();
      for (int f : sub) offs.push_back(local(f, j, k));
      const Vec3 m = median3(offs);
      dev.clear();
      for (const auto& x : offs) dev.push_back((x - m).norm());
      const double d = quantile(dev, 0.5);
      if (d < best_dev) {
        best_dev = d;
        best = j;
      }
    }
    offs.clear();
    for (int f : frames) offs.push_back(local(f, best, k));
    const Vec3 off = median3(offs);
    for (int f = 0; f < F; ++f) {
      if (!s.valid[f]) continue;
      const size_t jj = static_cast<size_t>(f) * J + best;
      rec[static_cast<size_t>(f) * K + k] = s.joint_positions[jj] + s.joint_rotations[jj] * off;
    }
    if (attached) (*attached)[k] = best;
  }
  return rec;
}

Json qa_report(const Take& t, const TakeSolution& s, const std::vector<std::string>& names,
               const std::vector<std::string>& joint_names, const std::vector<int>& parents, const QaOptions& o,
               const Json& extra) {
  const int F = t.frames, K = t.markers, J = s.joints;
  if (s.frames != F || s.markers != K || static_cast<int>(names.size()) != K || static_cast<int>(parents.size()) != J ||
      static_cast<int>(joint_names.size()) != J)
    throw Error("qa_report: take, solution and names differ in size");
  const double fps = t.fps > 0 ? t.fps : 120.0;
  auto idx = [K](int f, int k) { return static_cast<size_t>(f) * K + k; };
  std::vector<int> attached;
  const std::vector<Vec3> rec = qa_reconstruction(t, s, names, joint_names, o, &attached);
  auto dist = [&](int f, int a, int b) {  // observed a to reconstructed b
    return (t.positions[idx(f, a)].cast<double>() - rec[idx(f, b)]).norm();
  };

  // Outliers per frame, then swaps among them.
  std::vector<std::vector<std::pair<int, double>>> spike_hits(K);
  std::map<std::pair<int, int>, std::vector<std::pair<int, double>>> swap_hits;
  std::vector<std::vector<double>> res(K);
  std::vector<int> out;
  for (int f = 0; f < F; ++f) {
    if (!s.valid[f]) continue;
    out.clear();
    for (int k = 0; k < K; ++k) {
      if (!t.visible[idx(f, k)]) continue;
      const double d = dist(f, k, k);
      res[k].push_back(d);
      if (d > o.spike_m) out.push_back(k);
    }
    std::vector<char> in_swap(out.size(), 0);
    for (size_t i = 0; i < out.size(); ++i)
      for (size_t j = i + 1; j < out.size(); ++j) {
        const int a = out[i], b = out[j];
        if (dist(f, a, b) < o.swap_near_m && dist(f, b, a) < o.swap_near_m) {
          swap_hits[{a, b}].emplace_back(f, std::max(dist(f, a, a), dist(f, b, b)));
          in_swap[i] = in_swap[j] = 1;
        }
      }
    for (size_t i = 0; i < out.size(); ++i)
      if (!in_swap[i]) spike_hits[out[i]].emplace_back(f, dist(f, out[i], out[i]));
  }

  const auto filled = [&] {
    std::vector<std::uint8_t> m(t.visible.size(), 0);
    for (int f = 0; f < F; ++f)
      if (s.valid[f])
        for (int k = 0; k < K; ++k) m[idx(f, k)] = t.visible[idx(f, k)] ? 0 : 1;
    return m;
  }();

  Json markers = Json::array();
  std::vector<double> all_res;
  std::int64_t missing_total = 0, filled_total = 0, spike_samples = 0;
  int spike_ranges = 0;
  for (int k = 0; k < K; ++k) {
    std::vector<std::pair<int, double>> gap_frames, fill_frames;
    for (int f = 0; f < F; ++f) {
      if (!t.visible[idx(f, k)]) gap_frames.emplace_back(f, 0.0);
      if (filled[idx(f, k)]) fill_frames.emplace_back(f, 0.0);
    }
    const auto gaps = ranges_of(gap_frames, 0);
    const auto fills = ranges_of(fill_frames, 0);
    int longest = 0;
    for (const auto& g : gaps) longest = std::max(longest, g.frames);
    missing_total += static_cast<std::int64_t>(gap_frames.size());
    filled_total += static_cast<std::int64_t>(fill_frames.size());
    std::vector<double>& r = res[k];
    all_res.insert(all_res.end(), r.begin(), r.end());
    Json rj = {{"n", r.size()}};
    if (!r.empty()) {
      const double mx = *std::max_element(r.begin(), r.end());
      rj["median"] = r6(quantile(r, 0.5));
      rj["p95"] = r6(quantile(r, 0.95));
      rj["max"] = r6(mx);
    } else {
      rj["median"] = rj["p95"] = rj["max"] = nullptr;
    }
    const auto spikes = ranges_of(spike_hits[k], o.merge_gap_frames);
    spike_ranges += static_cast<int>(spikes.size());
    spike_samples += static_cast<std::int64_t>(spike_hits[k].size());
    markers.push_back({{"name", names[k]},
                       {"labelled", t.labels.input_of_model.empty() || t.labels.input_of_model[k] >= 0},
                       {"attached_to", attached[k] >= 0 ? Json(joint_names[attached[k]]) : Json(nullptr)},
                       {"gap_frames", gap_frames.size()},
                       {"gap_percent", F ? r6(100.0 * static_cast<double>(gap_frames.size()) / F) : 0.0},
                       {"gaps", gaps.size()},
                       {"longest_gap_frames", longest},
                       {"longest_gap_s", r6(longest / fps)},
                       {"filled", fill_frames.size()},
                       {"filled_ranges", ranges_json(fills, o.max_ranges, fps, false)},
                       {"filled_range_count", fills.size()},
                       {"residual_m", rj},
                       {"spike_frames", spike_hits[k].size()},
                       {"spikes", ranges_json(spikes, o.max_ranges, fps, true)},
                       {"spike_range_count", spikes.size()}});
  }
  Json swaps = Json::array();
  for (const auto& [pair, hits] : swap_hits)
    for (const auto& r : ranges_of(hits, o.merge_gap_frames))
      swaps.push_back({{"a", names[pair.first]},
                       {"b", names[pair.second]},
                       {"first", r.first},
                       {"last", r.last},
                       {"frames", r.frames},
                       {"start_s", r6(r.first / fps)},
                       {"max_m", r6(r.max_m)}});

  Json bones = Json::array();
  double worst_std = -1;
  std::string worst_bone;
  for (int j = 0; j < J; ++j) {
    const int p = parents[j];
    if (p < 0) continue;
    double sum = 0, sum2 = 0, mn = INFINITY, mx = 0;
    int n = 0;
    for (int f = 0; f < F; ++f) {
      if (!s.valid[f]) continue;
      const double d =
          (s.joint_positions[static_cast<size_t>(f) * J + j] - s.joint_positions[static_cast<size_t>(f) * J + p]).norm();
      sum += d;
      sum2 += d * d;
      mn = std::min(mn, d);
      mx = std::max(mx, d);
      ++n;
    }
    Json b = {{"joint", joint_names[j]}, {"parent", joint_names[p]}, {"frames", n}};
    if (n > 0) {
      const double mean = sum / n, sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
      b["mean_m"] = r6(mean);
      b["std_m"] = r6(sd);
      b["min_m"] = r6(mn);
      b["max_m"] = r6(mx);
      b["std_percent"] = mean > 0 ? r6(100.0 * sd / mean) : 0.0;
      if (sd > worst_std) {
        worst_std = sd;
        worst_bone = joint_names[p] + "-" + joint_names[j];
      }
    }
    bones.push_back(b);
  }

  int valid = 0;
  for (int f = 0; f < F; ++f) valid += s.valid[f] ? 1 : 0;
  Json take = extra.is_object() ? extra : Json::object();
  take["source"] = t.source;
  take["format"] = t.format;
  take["fps"] = fps;
  take["frames"] = F;
  take["valid_frames"] = valid;
  take["markers"] = K;
  Json summary;
  summary["samples"] = static_cast<std::int64_t>(F) * K;
  summary["missing_percent"] = F > 0 && K > 0 ? r6(100.0 * static_cast<double>(missing_total) / (static_cast<double>(F) * K)) : 0.0;
  summary["filled_samples"] = filled_total;
  summary["unfilled_samples"] = missing_total - filled_total;
  std::vector<double> tmp = all_res;
  summary["residual_median_m"] = tmp.empty() ? Json(nullptr) : Json(r6(quantile(tmp, 0.5)));
  summary["residual_p95_m"] = tmp.empty() ? Json(nullptr) : Json(r6(quantile(tmp, 0.95)));
  summary["residual_max_m"] = tmp.empty() ? Json(nullptr) : Json(r6(*std::max_element(tmp.begin(), tmp.end())));
  summary["spike_ranges"] = spike_ranges;
  summary["spike_samples"] = spike_samples;
  summary["swap_ranges"] = swaps.size();
  summary["bone_std_max_m"] = worst_std >= 0 ? Json(r6(worst_std)) : Json(nullptr);
  summary["bone_std_max"] = worst_bone;
  double std_sum = 0;
  int nb = 0;
  for (const auto& b : bones)
    if (b.contains("std_m")) std_sum += b["std_m"].get<double>(), ++nb;
  summary["bone_std_mean_m"] = nb ? r6(std_sum / nb) : 0.0;

  Json rep;
  rep["format"] = "openmocap-qa";
  rep["version"] = 1;
  rep["take"] = take;
  rep["labels"] = {{"missing", t.labels.missing},       {"unknown", t.labels.unknown},
                   {"unlabelled", t.labels.unlabelled}, {"ignored", t.labels.ignored},
                   {"extra", t.labels.extra},           {"how", t.labels.how}};
  rep["thresholds"] = {{"reconstruction", o.reconstruction}, {"layout", o.layout}, {"spike_m", o.spike_m}, {"swap_near_m", o.swap_near_m}, {"merge_gap_frames", o.merge_gap_frames}};
  rep["summary"] = summary;
  rep["markers"] = markers;
  rep["swaps"] = swaps;
  rep["bones"] = bones;
  return rep;
}

std::string qa_summary(const Json& r) {
  const Json& s = r.at("summary");
  std::string out = fmt::format(
      "QA: {} frames ({} solved), {:.2f} % samples missing, {} filled; residual median {} mm, p95 {} mm, max {} mm\n",
      r["take"]["frames"].get<int>(), r["take"]["valid_frames"].get<int>(), s["missing_percent"].get<double>(),
      s["filled_samples"].get<std::int64_t>(), mm(s["residual_median_m"]), mm(s["residual_p95_m"]),
      mm(s["residual_max_m"]));
  // Markers with the most spike frames.
  std::vector<std::pair<std::int64_t, std::string>> sp;
  for (const auto& m : r["markers"])
    if (m["spike_frames"].get<std::int64_t>() > 0)
      sp.emplace_back(m["spike_frames"].get<std::int64_t>(), m["name"].get<std::string>());
  std::sort(sp.rbegin(), sp.rend());
  std::string top;
  for (size_t i = 0; i < sp.size() && i < 5; ++i) top += fmt::format("{}{} ({})", i ? ", " : "", sp[i].second, sp[i].first);
  out += fmt::format("  spikes (> {:.0f} mm from the reconstruction): {} ranges, {} samples{}\n",
                     r["thresholds"]["spike_m"].get<double>() * 1000, s["spike_ranges"].get<int>(),
                     s["spike_samples"].get<std::int64_t>(), top.empty() ? "" : "; most: " + top);
  std::string sw;
  for (size_t i = 0; i < r["swaps"].size() && i < 5; ++i) {
    const auto& x = r["swaps"][i];
    sw += fmt::format("{}{}<->{} frames {}-{}", i ? ", " : "", x["a"].get<std::string>(), x["b"].get<std::string>(),
                      x["first"].get<int>(), x["last"].get<int>());
  }
  out += fmt::format("  suspected label swaps: {}{}\n", r["swaps"].size(), sw.empty() ? "" : " (" + sw + ")");
  out += fmt::format("  bone length std: mean {} mm, max {} mm ({})\n", mm(s["bone_std_mean_m"]), mm(s["bone_std_max_m"]),
                     s["bone_std_max"].get<std::string>());
  return out;
}

std::string qa_html(const Json& r) {
  const Json& s = r.at("summary");
  const Json& t = r.at("take");
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>QA: " +
       xml_escape(t.value("source", std::string("take"))) + "</title>\n<style>\n"
       "body{font:14px/1.4 system-ui,sans-serif;margin:1.5em;color:#222}h1{font-size:1.4em}h2{font-size:1.15em;"
       "margin-top:1.6em}table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;"
       "text-align:right}th{background:#f0f0f0}td.l,th.l{text-align:left}.bad{background:#fdd}.warn{background:#ffe9b3}"
       ".ok{background:#e6f6e6}.bar{display:inline-block;height:10px;background:#c33;vertical-align:middle}"
       "code{background:#f4f4f4;padding:0 3px}.small{color:#666;font-size:12px}\n</style></head><body>\n";
  h += "<h1>Take QA report</h1>\n<p><code>" + xml_escape(t.value("source", std::string())) + "</code> (" +
       xml_escape(t.value("format", std::string())) + "), " + fmt::format("{} frames at {} Hz, {} solved", t["frames"].get<int>(),
                                                                      t["fps"].get<double>(), t["valid_frames"].get<int>()) +
       "</p>\n";
  h += "<table>";
  auto row = [&](const std::string& k, const std::string& v, const char* cls = "") {
    h += std::string("<tr><th class=\"l\">") + xml_escape(k) + "</th><td class=\"l " + cls + "\">" + xml_escape(v) + "</td></tr>\n";
  };
  for (const char* k : {"units", "units_reason", "up", "up_reason", "model", "layout", "first_frame"})
    if (t.contains(k)) row(k, t[k].is_string() ? t[k].get<std::string>() : t[k].dump());
  row("missing samples", fmt::format("{:.2f} %", s["missing_percent"].get<double>()));
  row("filled samples", fmt::format("{}", s["filled_samples"].get<std::int64_t>()));
  row("residual median / p95 / max", mm(s["residual_median_m"]) + " / " + mm(s["residual_p95_m"]) + " / " +
                                         mm(s["residual_max_m"]) + " mm");
  row("spikes", fmt::format("{} ranges, {} samples", s["spike_ranges"].get<int>(), s["spike_samples"].get<std::int64_t>()),
      s["spike_ranges"].get<int>() ? "warn" : "ok");
  row("suspected swaps", fmt::format("{}", r["swaps"].size()), r["swaps"].empty() ? "ok" : "bad");
  row("bone length std (mean / max)",
      mm(s["bone_std_mean_m"]) + " / " + mm(s["bone_std_max_m"]) + " mm (" + s["bone_std_max"].get<std::string>() + ")");
  if (t.contains("warnings"))
    for (const auto& w : t["warnings"]) row("warning", w.get<std::string>(), "warn");
  h += "</table>\n";

  const Json& L = r.at("labels");
  h += "<h2>Labels</h2>\n<table>";
  for (const char* k : {"missing", "unknown", "unlabelled", "ignored"}) {
    std::string v;
    for (const auto& x : L[k]) v += (v.empty() ? "" : ", ") + (x.get<std::string>().empty() ? "(empty)" : x.get<std::string>());
    row(std::string(k) + (std::string(k) == "missing" ? " (occluded throughout)" : ""), v.empty() ? "none" : v,
        std::string(k) == "missing" && !v.empty() ? "warn" : "");
  }
  h += "</table>\n";

  const bool skel = r["thresholds"].value("reconstruction", std::string("skeleton")) == "skeleton";
  h += std::string("<h2>Markers</h2>\n<p class=\"small\">Residual: distance between the observed marker and its "
                   "reconstruction (") +
       (skel ? "the marker rigidly attached to the solved joint it rides, at its median offset"
             : "the solver's corrected marker") +
       "), visible samples of solved frames. Spike: a visible marker more than " +
       fmt::format("{:.0f}", r["thresholds"]["spike_m"].get<double>() * 1000) +
       " mm from its reconstruction that is not part of a swap.</p>\n<table><tr><th class=\"l\">marker</th><th>gap %</th>"
       "<th class=\"l\"></th><th class=\"l\">rides</th><th>gaps</th><th>longest gap (frames / s)</th><th>filled</th><th class=\"l\">filled ranges</th>"
       "<th>residual median mm</th><th>p95 mm</th><th>max mm</th><th>spike frames</th><th class=\"l\">spike ranges</th></tr>\n";
  for (const auto& m : r["markers"]) {
    const double gp = m["gap_percent"].get<double>();
    std::string fr;
    for (const auto& x : m["filled_ranges"])
      fr += fmt::format("{}{}-{}", fr.empty() ? "" : ", ", x["first"].get<int>(), x["last"].get<int>());
    if (m["filled_range_count"].get<size_t>() > m["filled_ranges"].size()) fr += ", ...";
    std::string sr;
    for (const auto& x : m["spikes"])
      sr += fmt::format("{}{}-{} ({:.0f} mm)", sr.empty() ? "" : ", ", x["first"].get<int>(), x["last"].get<int>(),
                        x["max_m"].get<double>() * 1000);
    if (m["spike_range_count"].get<size_t>() > m["spikes"].size()) sr += ", ...";
    const bool spiky = m["spike_frames"].get<std::int64_t>() > 0;
    h += fmt::format(
        "<tr><td class=\"l\">{}</td><td class=\"{}\">{:.2f}</td><td class=\"l\"><span class=\"bar\" style=\"width:{}px\">"
        "</span></td><td class=\"l small\">{}</td><td>{}</td><td>{} / {:.3f}</td><td>{}</td><td class=\"l small\">{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td class=\"{}\">{}</td><td class=\"l small\">{}</td></tr>\n",
        xml_escape(m["name"].get<std::string>()), gp >= 99.999 ? "bad" : (gp > 10 ? "warn" : ""), gp,
        static_cast<int>(std::round(gp)),
        xml_escape(m["attached_to"].is_string() ? m["attached_to"].get<std::string>() : std::string("-")), m["gaps"].get<std::int64_t>(), m["longest_gap_frames"].get<int>(),
        m["longest_gap_s"].get<double>(), m["filled"].get<std::int64_t>(), xml_escape(fr), mm(m["residual_m"]["median"]),
        mm(m["residual_m"]["p95"]), mm(m["residual_m"]["max"]), spiky ? "warn" : "", m["spike_frames"].get<std::int64_t>(),
        xml_escape(sr));
  }
  h += "</table>\n";

  h += "<h2>Suspected label swaps</h2>\n";
  if (r["swaps"].empty()) {
    h += "<p>None.</p>\n";
  } else {
    h += "<table><tr><th class=\"l\">markers</th><th>first</th><th>last</th><th>frames</th><th>max mm</th></tr>\n";
    for (const auto& x : r["swaps"])
      h += fmt::format("<tr><td class=\"l\">{} &lt;-&gt; {}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.0f}</td></tr>\n",
                       xml_escape(x["a"].get<std::string>()), xml_escape(x["b"].get<std::string>()), x["first"].get<int>(),
                       x["last"].get<int>(), x["frames"].get<int>(), x["max_m"].get<double>() * 1000);
    h += "</table>\n";
  }

  h += "<h2>Bone-length stability</h2>\n<p class=\"small\">Distance between each solved joint and its parent over the "
       "solved frames.</p>\n<table><tr><th class=\"l\">bone</th><th>mean mm</th><th>std mm</th><th>std %</th><th>min mm"
       "</th><th>max mm</th></tr>\n";
  for (const auto& b : r["bones"]) {
    if (!b.contains("mean_m")) continue;
    const double pct = b["std_percent"].get<double>();
    h += fmt::format("<tr><td class=\"l\">{} - {}</td><td>{}</td><td>{}</td><td class=\"{}\">{:.1f}</td><td>{}</td>"
                     "<td>{}</td></tr>\n",
                     xml_escape(b["parent"].get<std::string>()), xml_escape(b["joint"].get<std::string>()), mm(b["mean_m"]),
                     mm(b["std_m"]), pct > 10 ? "bad" : (pct > 5 ? "warn" : ""), pct, mm(b["min_m"]), mm(b["max_m"]));
  }
  h += "</table>\n<p class=\"small\">Written by openmocap solve.</p>\n</body></html>\n";
  return h;
}

}  // namespace omc
