#include "openmocap/capture/occlusion_stats.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <unordered_map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/sfu_text.hpp"

namespace omc {

namespace fs = std::filesystem;

// --- OcclusionStats accessors -------------------------------------------------

std::vector<std::string> OcclusionStats::marker_names() const {
  std::vector<std::string> v;
  for (auto& m : markers) v.push_back(m.name);
  return v;
}

std::vector<double> OcclusionStats::occlusion_probability() const {
  std::vector<double> v;
  for (auto& m : markers) v.push_back(m.occlusion_probability());
  return v;
}

std::int64_t OcclusionStats::samples() const {
  std::int64_t s = 0;
  for (auto& m : markers) s += m.frames;
  return s;
}

std::int64_t OcclusionStats::missing_samples() const {
  std::int64_t s = 0;
  for (auto& m : markers) s += m.missing_frames;
  return s;
}

double OcclusionStats::missing_fraction() const {
  auto s = samples();
  return s ? double(missing_samples()) / double(s) : 0.0;
}

std::int64_t OcclusionStats::gap_count() const {
  std::int64_t s = 0;
  for (auto& [len, n] : gap_lengths) s += n;
  return s;
}

double OcclusionStats::mean_gap_frames() const {
  std::int64_t gaps = 0, total = 0;
  for (auto& [len, n] : gap_lengths) gaps += n, total += std::int64_t(len) * n;
  return gaps ? double(total) / double(gaps) : 0.0;
}

std::vector<std::int64_t> OcclusionStats::binned_gaps(const std::vector<int>& lb) const {
  if (lb.empty() || lb[0] < 1 || !std::is_sorted(lb.begin(), lb.end()) ||
      std::adjacent_find(lb.begin(), lb.end()) != lb.end())
    throw Error("gap bins: lower bounds must be ascending, distinct and >= 1");
  std::vector<std::int64_t> out(lb.size(), 0);
  for (auto& [len, n] : gap_lengths) {
    auto it = std::upper_bound(lb.begin(), lb.end(), len);
    if (it == lb.begin()) continue;
    out[static_cast<size_t>(it - lb.begin()) - 1] += n;
  }
  return out;
}

const MarkerOcclusion* OcclusionStats::find(const std::string& name) const {
  for (auto& m : markers)
    if (m.name == name) return &m;
  return nullptr;
}

// --- computing and merging ------------------------------------------------------

OcclusionStats compute_stats(const std::vector<std::string>& names, int frames, const std::uint8_t* visible) {
  if (frames < 0) throw Error("compute_stats: negative frame count");
  const size_t K = names.size();
  if (frames > 0 && K > 0 && visible == nullptr) throw Error("compute_stats: no visibility mask");
  OcclusionStats s;
  s.frames = frames;
  s.takes = 1;
  s.markers.resize(K);
  for (size_t k = 0; k < K; ++k) {
    MarkerOcclusion& m = s.markers[k];
    m.name = names[k];
    m.frames = frames;
    std::int64_t run = 0;
    for (int f = 0; f <= frames; ++f) {
      const bool missing = f < frames && visible[static_cast<size_t>(f) * K + k] == 0;
      if (missing) {
        ++run;
        ++m.missing_frames;
      } else if (run > 0) {  // a run ends here, or at the end of the take
        ++m.gap_count;
        m.max_gap_frames = std::max(m.max_gap_frames, run);
        ++s.gap_lengths[static_cast<int>(run)];
        run = 0;
      }
    }
  }
  return s;
}

OcclusionStats compute_stats(const MarkerSequence& seq) {
  const size_t n = static_cast<size_t>(seq.frames) * seq.labels.size();
  if (seq.visible.size() != n) throw Error("compute_stats: visibility mask size does not match frames x markers");
  OcclusionStats s = compute_stats(seq.labels, seq.frames, seq.visible.data());
  if (seq.residual.size() == n)
    for (size_t i = 0; i < n; ++i) s.gap_filled_samples += seq.visible[i] && seq.residual[i] == 0.0f;
  return s;
}

void merge(OcclusionStats& a, const OcclusionStats& b) {
  std::unordered_map<std::string, size_t> index;
  for (size_t i = 0; i < a.markers.size(); ++i) index.emplace(a.markers[i].name, i);
  for (const auto& m : b.markers) {
    auto it = index.find(m.name);
    if (it == index.end()) {
      index.emplace(m.name, a.markers.size());
      a.markers.push_back(m);
      continue;
    }
    MarkerOcclusion& t = a.markers[it->second];
    t.frames += m.frames;
    t.missing_frames += m.missing_frames;
    t.gap_count += m.gap_count;
    t.max_gap_frames = std::max(t.max_gap_frames, m.max_gap_frames);
  }
  for (auto& [len, n] : b.gap_lengths) a.gap_lengths[len] += n;
  a.frames += b.frames;
  a.takes += b.takes;
  a.gap_filled_samples += b.gap_filled_samples;
  a.sources.insert(a.sources.end(), b.sources.begin(), b.sources.end());
}

OcclusionStats merged(const std::vector<OcclusionStats>& all) {
  OcclusionStats s;
  for (auto& x : all) merge(s, x);
  return s;
}

// --- JSON -------------------------------------------------------------------------

namespace {

std::string bin_label(const std::vector<int>& lb, size_t i) {
  if (i + 1 == lb.size()) return fmt::format(">{}", lb[i] - 1);
  int hi = lb[i + 1] - 1;
  return hi == lb[i] ? fmt::format("{}", lb[i]) : fmt::format("{}-{}", lb[i], hi);
}

}  // namespace

Json to_json(const OcclusionStats& s) {
  Json j;
  std::vector<std::int64_t> missing, frames, gaps, maxg;
  std::vector<double> mean_gap;
  for (auto& m : s.markers) {
    missing.push_back(m.missing_frames);
    frames.push_back(m.frames);
    gaps.push_back(m.gap_count);
    maxg.push_back(m.max_gap_frames);
    mean_gap.push_back(m.mean_gap_frames());
  }
  j["markers"] = s.marker_names();
  j["occlusion_probability"] = s.occlusion_probability();
  j["missing_frames"] = missing;
  j["marker_frames"] = frames;
  j["gap_count"] = gaps;
  j["max_gap_frames"] = maxg;
  j["marker_mean_gap_frames"] = mean_gap;
  Json bins = Json::array();
  const auto& lb = kDefaultGapBinLowerBounds;
  auto counts = s.binned_gaps(lb);
  for (size_t i = 0; i < lb.size(); ++i) {
    Json b = {{"label", bin_label(lb, i)}, {"min", lb[i]}, {"count", counts[i]}};
    b["max"] = i + 1 < lb.size() ? Json(lb[i + 1] - 1) : Json(nullptr);
    bins.push_back(b);
  }
  Json lengths = Json::object();
  for (auto& [len, n] : s.gap_lengths) lengths[std::to_string(len)] = n;
  j["gap_histogram"] = {{"bins", bins}, {"lengths", lengths}};
  j["frames"] = s.frames;
  j["takes"] = s.takes;
  j["samples"] = s.samples();
  j["missing_samples"] = s.missing_samples();
  j["missing_fraction"] = s.missing_fraction();
  j["total_gaps"] = s.gap_count();
  j["mean_gap_frames"] = s.mean_gap_frames();
  j["gap_filled_samples"] = s.gap_filled_samples;
  j["sources"] = s.sources;
  return j;
}

OcclusionStats from_json(const Json& j, const std::string& file) {
  OcclusionStats s;
  auto names = json_get<std::vector<std::string>>(j, "markers", file);
  auto missing = json_get<std::vector<std::int64_t>>(j, "missing_frames", file);
  auto frames = json_get<std::vector<std::int64_t>>(j, "marker_frames", file);
  auto gaps = json_get<std::vector<std::int64_t>>(j, "gap_count", file);
  auto maxg = json_get<std::vector<std::int64_t>>(j, "max_gap_frames", file);
  const size_t K = names.size();
  if (missing.size() != K || frames.size() != K || gaps.size() != K || maxg.size() != K)
    throw_json_error(file, "per-marker arrays (missing_frames, marker_frames, gap_count, max_gap_frames) must have "
                           "one entry per marker");
  for (size_t k = 0; k < K; ++k) {
    if (missing[k] < 0 || frames[k] < 0 || missing[k] > frames[k] || gaps[k] < 0 || gaps[k] > missing[k] ||
        maxg[k] < 0 || maxg[k] > missing[k])
      throw_json_error(file, fmt::format("inconsistent counts for marker '{}'", names[k]));
    s.markers.push_back({names[k], frames[k], missing[k], gaps[k], maxg[k]});
  }
  if (!j.contains("gap_histogram") || !j["gap_histogram"].is_object())
    throw_json_error(file, "missing key 'gap_histogram'");
  auto lengths = json_get<std::map<std::string, std::int64_t>>(j["gap_histogram"], "lengths", file, "gap_histogram");
  for (auto& [key, n] : lengths) {
    int len = 0;
    try {
      size_t used = 0;
      len = std::stoi(key, &used);
      if (used != key.size()) throw std::invalid_argument(key);
    } catch (const std::exception&) {
      throw_json_error(file, fmt::format("gap_histogram.lengths: key '{}' is not an integer length", key));
    }
    if (len < 1 || n < 0) throw_json_error(file, fmt::format("gap_histogram.lengths: bad entry '{}': {}", key, n));
    if (n) s.gap_lengths[len] = n;
  }
  s.frames = json_get<std::int64_t>(j, "frames", file);
  s.takes = j.value("takes", std::int64_t{1});
  s.gap_filled_samples = j.value("gap_filled_samples", std::int64_t{0});
  if (j.contains("sources")) s.sources = json_get<std::vector<std::string>>(j, "sources", file);
  return s;
}

// --- files ------------------------------------------------------------------------

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool is_stats_input(const fs::path& p) {
  const std::string e = lower(p.extension().string());
  return e == ".c3d" || e == ".txt" || e == ".npz";
}

/// SFU exports start with a "Frames\t" header line; other .txt files in a
/// folder (label lists, READMEs) are skipped when walking folders.
bool looks_like_sfu(const fs::path& p) {
  std::string head = read_file(p).substr(0, 4096);
  for (auto line : split_lines(head))
    if (line.rfind("Frames\t", 0) == 0) return true;
  return false;
}

OcclusionStats stats_from_npz(const fs::path& path) {
  NpzArchive z = read_npz(path);
  const std::string name = path.string();
  auto m1 = z.find("M1");
  auto vis = z.find("visible");
  size_t F = 0, K = 0;
  std::vector<std::uint8_t> visible;
  if (vis != z.end()) {
    if (vis->second.shape.size() != 2) throw Error::in_file(name, "key 'visible' must have shape (frames, markers)");
    F = vis->second.shape[0];
    K = vis->second.shape[1];
    for (auto v : vis->second.to_ints()) visible.push_back(v != 0);
  } else if (m1 != z.end()) {
    const auto& a = m1->second;
    if (a.shape.size() != 3 || a.shape[2] != 3) throw Error::in_file(name, "key 'M1' must have shape (frames, markers, 3)");
    F = a.shape[0];
    K = a.shape[1];
    auto v = a.to_floats();
    visible.resize(F * K);
    for (size_t i = 0; i < F * K; ++i) visible[i] = !(v[3 * i] == 0 && v[3 * i + 1] == 0 && v[3 * i + 2] == 0);
  } else {
    throw Error::in_file(name, "npz has neither 'visible' nor 'M1' (not a marker shard)");
  }
  std::vector<std::string> names;
  if (auto it = z.find("marker_names"); it != z.end()) {
    names = it->second.to_strings();
    if (names.size() != K)
      throw Error::in_file(name, fmt::format("'marker_names' has {} names for {} markers", names.size(), K));
  } else {
    for (size_t k = 0; k < K; ++k) names.push_back(fmt::format("m{}", k));
  }
  return compute_stats(names, static_cast<int>(F), visible.data());
}

}  // namespace

std::vector<fs::path> collect_stats_inputs(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> out;
  for (const auto& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<fs::path> found;
      for (auto& e : fs::recursive_directory_iterator(in, ec)) {
        if (!e.is_regular_file() || !is_stats_input(e.path())) continue;
        if (lower(e.path().extension().string()) == ".txt" && !looks_like_sfu(e.path())) continue;
        found.push_back(e.path());
      }
      if (ec) throw Error::in_file(in.string(), "cannot list folder: " + ec.message());
      if (found.empty()) throw Error::in_file(in.string(), "folder holds no .c3d, SFU .txt or .npz file");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(in, ec)) {
      if (!is_stats_input(in))
        throw Error::in_file(in.string(), "unsupported input (expected .c3d, SFU .txt, .npz or a folder)");
      out.push_back(in);
    } else {
      throw Error::in_file(in.string(), "file not found");
    }
  }
  return out;
}

OcclusionStats stats_from_file(const fs::path& path) {
  const std::string e = lower(path.extension().string());
  OcclusionStats s;
  if (e == ".c3d") {
    s = compute_stats(read_c3d_markers(path));
  } else if (e == ".txt") {
    if (!looks_like_sfu(path)) throw Error::in_file(path.string(), "not an SFU text export (no 'Frames<TAB>' header line)");
    s = compute_stats(read_sfu_text(path));
  } else if (e == ".npz") {
    s = stats_from_npz(path);
  } else {
    throw Error::in_file(path.string(), "unsupported input (expected .c3d, SFU .txt, .npz or a folder)");
  }
  s.sources = {path.string()};
  return s;
}

// --- KL -----------------------------------------------------------------------------

std::string canonical_marker_name(const std::string& name, bool strip) {
  std::string n = name;
  if (strip) {
    auto c = n.rfind(':');
    if (c != std::string::npos) n = n.substr(c + 1);
  }
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char ch) { return std::toupper(ch); });
  return n;
}

namespace {

/// Normalises `w` (uniform when it sums to 0), adds epsilon, renormalises.
std::vector<double> smoothed(const std::vector<double>& w, double eps) {
  double sum = 0;
  for (double x : w) sum += x;
  const size_t n = w.size();
  std::vector<double> p(n);
  for (size_t i = 0; i < n; ++i) {
    const double q = sum > 0 ? w[i] / sum : 1.0 / n;
    p[i] = (q + eps) / (1.0 + n * eps);
  }
  return p;
}

double kl(const std::vector<double>& p, const std::vector<double>& q) {
  double d = 0;
  for (size_t i = 0; i < p.size(); ++i)
    if (p[i] > 0) d += p[i] * std::log(p[i] / q[i]);
  return std::max(0.0, d);  // rounding can give -1e-17
}

}  // namespace

KlResult kl_divergence(const OcclusionStats& p, const OcclusionStats& q, const KlOptions& o) {
  if (!(o.epsilon > 0) || !std::isfinite(o.epsilon)) throw Error("KL options: epsilon must be > 0 (it keeps KL finite)");
  KlResult r;
  // (a) markers present in both, matched by canonical name.
  std::map<std::string, double> qprob;
  std::set<std::string> pnames;
  for (auto& m : q.markers) {
    auto key = canonical_marker_name(m.name, o.strip_subject_prefix);
    if (!qprob.count(key)) qprob[key] = m.occlusion_probability();
  }
  std::vector<double> wp, wq;
  std::set<std::string> matched;
  for (auto& m : p.markers) {
    auto key = canonical_marker_name(m.name, o.strip_subject_prefix);
    auto it = qprob.find(key);
    if (it == qprob.end()) {
      r.unmatched_p.push_back(m.name);
      continue;
    }
    if (!matched.insert(key).second) continue;  // duplicate canonical name in P
    wp.push_back(m.occlusion_probability());
    wq.push_back(it->second);
  }
  for (auto& m : q.markers)
    if (!matched.count(canonical_marker_name(m.name, o.strip_subject_prefix))) r.unmatched_q.push_back(m.name);
  r.matched_markers = static_cast<int>(wp.size());
  if (wp.empty())
    throw Error(fmt::format("KL divergence: no marker name is shared by the two statistics (e.g. '{}' vs '{}'; names "
                            "are matched after dropping a 'Subject:' prefix, case-insensitively)",
                            p.markers.empty() ? "" : p.markers[0].name, q.markers.empty() ? "" : q.markers[0].name));
  r.markers = kl(smoothed(wp, o.epsilon), smoothed(wq, o.epsilon));
  // (b) binned gap lengths.
  auto bp = p.binned_gaps(o.gap_bins), bq = q.binned_gaps(o.gap_bins);
  std::vector<double> gp(bp.begin(), bp.end()), gq(bq.begin(), bq.end());
  r.gaps = kl(smoothed(gp, o.epsilon), smoothed(gq, o.epsilon));
  r.combined = o.marker_weight * r.markers + o.gap_weight * r.gaps;
  return r;
}

}  // namespace omc
