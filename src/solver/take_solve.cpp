// Solving a take: input reading + label mapping, per-frame solve, skeleton +
// motion for BVH, JSON / npz data (take_solve.hpp).
#include "openmocap/solver/take_solve.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/sfu_text.hpp"
#include "openmocap/io/trc.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/solver/metrics.hpp"
#include "openmocap/core/text.hpp"

namespace omc {

namespace fs = std::filesystem;

fs::path default_model_dir() {
  if (const char* env = std::getenv("OPENMOCAP_MODEL"); env && *env) return env;
  return (assets_dir() / ".." / "models" / "default").lexically_normal();
}

namespace {
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return v.empty() ? std::string("none") : s;
}
}  // namespace

namespace {

void check_mapping(const LabelMap& m, const std::vector<std::string>& labels, const SolverConfig& c,
                   const std::string& source, const TakeReadOptions& options) {
  const int K = c.num_markers();
  if (options.check_layout && !options.label_map) {
    const auto fits = fit_builtin_layouts(labels);
    if (!fits.empty() && fits[0].layout != c.layout && fits[0].matched > m.matched())
      throw Error::in_file(source, fmt::format("no model for layout {}: the take's labels fit {} ({} of {} markers) "
                                               "better than the model's layout {} ({} of {}); pass --model with a {} "
                                               "model, or --label-map to map the labels onto {}",
                                               fits[0].layout, fits[0].layout, fits[0].matched, fits[0].size,
                                               c.layout, m.matched(), K, fits[0].layout, c.layout));
  }
  if (m.matched() < std::max(1, static_cast<int>(std::ceil(options.min_matched_fraction * K))))
    throw Error::in_file(source, fmt::format("the take's markers do not fit the model's layout {} ({} of {} model "
                                             "markers found): missing {}; extra {}",
                                             c.layout, m.matched(), K, join(m.missing), join(m.extra)));
}

// The Units field of a TRC header (line 3 under the "Units" of line 2):
// what read_trc converted from; "m" when it cannot be found.
std::string trc_units(const fs::path& path) {
  const std::string text = read_file(path);
  std::vector<std::string> lines;
  size_t a = 0;
  while (lines.size() < 3 && a < text.size()) {
    size_t b = text.find('\n', a);
    if (b == std::string::npos) b = text.size();
    lines.push_back(text.substr(a, b - a));
    a = b + 1;
  }
  if (lines.size() < 3) return "m";
  auto split = [](const std::string& l) {
    std::vector<std::string> v;
    size_t p = 0;
    while (true) {
      size_t q = l.find('\t', p);
      std::string f = l.substr(p, q == std::string::npos ? std::string::npos : q - p);
      while (!f.empty() && (f.back() == '\r' || f.back() == ' ')) f.pop_back();
      v.push_back(f);
      if (q == std::string::npos) break;
      p = q + 1;
    }
    return v;
  };
  const auto keys = split(lines[1]), vals = split(lines[2]);
  for (size_t i = 0; i < keys.size() && i < vals.size(); ++i)
    if (keys[i] == "Units") return to_lower(vals[i]);
  return "m";
}

}  // namespace

Take take_from_sequence(const MarkerSequence& seq, const SolverConfig& c, const std::string& source,
                        const TakeReadOptions& options) {
  Take t;
  t.source = source;
  t.format = seq.source_format;
  t.fps = seq.fps > 0 ? seq.fps : 120.0;
  t.frames = seq.frames;
  t.markers = c.num_markers();
  t.up_axis = seq.up_axis;
  t.input_labels = seq.labels;
  if (options.label_map && options.label_map->layout != c.layout)
    throw Error::in_file(options.label_map->source, fmt::format("label map is for layout {}, the model's layout is {}",
                                                                options.label_map->layout, c.layout));
  LabelMapOptions lo;
  lo.file = options.label_map;
  lo.source = source;
  t.labels = map_labels(seq.labels, c.marker_names, lo);
  check_mapping(t.labels, seq.labels, c, source, options);
  const int K = t.markers, N = seq.marker_count();
  t.positions.assign(static_cast<size_t>(t.frames) * K, Vec3f::Constant(NAN));
  t.visible.assign(static_cast<size_t>(t.frames) * K, 0);
  for (int f = 0; f < t.frames; ++f)
    for (int k = 0; k < K; ++k) {
      const int i = t.labels.input_of_model[k];
      if (i < 0) continue;
      const size_t src = static_cast<size_t>(f) * N + i, dst = static_cast<size_t>(f) * K + k;
      const Vec3f& p = seq.positions[src];
      if (seq.visible[src] && p.allFinite()) {
        t.positions[dst] = p;
        t.visible[dst] = 1;
      }
    }
  return t;
}

Take read_take(const fs::path& path, const SolverConfig& c, const TakeReadOptions& options) {
  if (!fs::exists(path)) throw Error::in_file(path.string(), "input not found");
  std::string ext = to_lower(path.extension().string());
  if (ext == ".c3d") {
    const C3dFile file = read_c3d(path);
    MarkerSequence seq = to_marker_sequence(file);
    Take t = take_from_sequence(seq, c, path.string(), options);
    t.format = "c3d";
    t.units = file.point_units.empty() ? std::string("mm") : to_lower(file.point_units);
    return t;
  }
  if (ext == ".trc") {
    MarkerSequence seq = read_trc(path);
    Take t = take_from_sequence(seq, c, path.string(), options);
    t.format = "trc";
    t.units = trc_units(path);
    return t;
  }
  if (ext == ".txt") {
    MarkerSequence seq = read_sfu_text(path);
    Take t = take_from_sequence(seq, c, path.string(), options);
    t.format = "sfu";
    t.units = "mm";
    return t;
  }
  if (ext != ".npz")
    throw Error::in_file(path.string(), "solve: unsupported input (expected an .npz shard / marker npz, a .c3d or "
                                        ".trc take, or an SFU .txt export)");
  const NpzArchive z = read_npz(path);
  const std::string key = z.count("M1") ? "M1" : (z.count("M") ? "M" : "");
  if (key.empty()) throw Error::in_file(path.string(), "npz has no marker array (key M1 or M)");
  const NpyArray& a = z.at(key);
  if (a.shape.size() != 3 || a.shape[2] != 3)
    throw Error::in_file(path.string(), "key " + key + " must have shape (F, K, 3)");
  const int F = static_cast<int>(a.shape[0]), N = static_cast<int>(a.shape[1]);
  MarkerSequence seq;
  seq.frames = F;
  seq.source_format = "npz";
  if (z.count("marker_names")) {
    seq.labels = z.at("marker_names").to_strings();
    if (static_cast<int>(seq.labels.size()) != N)
      throw Error::in_file(path.string(), fmt::format("marker_names has {} names for {} markers", seq.labels.size(), N));
  } else {
    if (N != c.num_markers())
      throw Error::in_file(path.string(), fmt::format("npz has no marker_names and {} markers; the model's layout {} "
                                                      "has {}", N, c.layout, c.num_markers()));
    seq.labels = c.marker_names;
  }
  if (z.count("fps") && z.at("fps").size() == 1) seq.fps = z.at("fps").to_doubles()[0];
  const auto v = a.to_floats();
  seq.positions.resize(static_cast<size_t>(F) * N);
  seq.visible.assign(static_cast<size_t>(F) * N, 1);
  std::vector<std::int64_t> vis;
  if (z.count("visible")) {
    const auto& va = z.at("visible");
    if (va.size() != static_cast<size_t>(F) * N)
      throw Error::in_file(path.string(), "key visible must have shape (F, K)");
    vis = va.to_ints();
  }
  for (size_t i = 0; i < seq.positions.size(); ++i) {
    seq.positions[i] = Vec3f(v[i * 3], v[i * 3 + 1], v[i * 3 + 2]);
    bool ok = seq.positions[i].allFinite();
    if (!vis.empty()) ok = ok && vis[i] != 0;
    else if (key == "M1") ok = ok && !(seq.positions[i].array() == 0.0f).all();  // occluded = (0, 0, 0)
    seq.visible[i] = ok ? 1 : 0;
  }
  Take t = take_from_sequence(seq, c, path.string(), options);
  t.format = "npz";
  // Ground truth of a dataset shard with the model's joints.
  const int J = c.num_joints();
  if (z.count("J_t") && z.count("J_R") && z.count("joint_names") && z.at("joint_names").to_strings() == c.joint_names &&
      z.at("J_t").size() == static_cast<size_t>(F) * J * 3 && z.at("J_R").size() == static_cast<size_t>(F) * J * 9) {
    const auto jt = z.at("J_t").to_doubles(), jr = z.at("J_R").to_doubles();
    t.gt_joints.resize(static_cast<size_t>(F) * J);
    t.gt_rotations.resize(static_cast<size_t>(F) * J);
    for (size_t i = 0; i < t.gt_joints.size(); ++i) {
      t.gt_joints[i] = Vec3(jt[i * 3], jt[i * 3 + 1], jt[i * 3 + 2]);
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 3; ++q) t.gt_rotations[i](r, q) = jr[i * 9 + r * 3 + q];
    }
    if (z.count("M") && z.at("M").size() == static_cast<size_t>(F) * N * 3 && t.labels.matched() == c.num_markers()) {
      const auto m = z.at("M").to_doubles();
      const int K = c.num_markers();
      t.gt_markers.resize(static_cast<size_t>(F) * K);
      for (int f = 0; f < F; ++f)
        for (int k = 0; k < K; ++k) {
          const size_t s = (static_cast<size_t>(f) * N + t.labels.input_of_model[k]) * 3;
          t.gt_markers[static_cast<size_t>(f) * K + k] = Vec3(m[s], m[s + 1], m[s + 2]);
        }
    }
  }
  return t;
}

TakeSolution solve_take(const SolverModel& model, const Take& take, int batch, const SolveOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int K = model.num_markers(), J = model.num_joints();
  if (take.markers != K) throw Error("solve: take has " + std::to_string(take.markers) + " markers, model " + std::to_string(K));
  TakeSolution s;
  s.frames = take.frames;
  s.markers = K;
  s.joints = J;
  s.fps = take.fps;
  s.mirror_average = options.mirror_average;
  s.mirror_rotation = model.mirrors_rotation(options);
  s.segment_refine = options.segment_refine && !model.segment_refiner().empty();
  s.joint_positions.resize(static_cast<size_t>(s.frames) * J);
  s.joint_rotations.resize(static_cast<size_t>(s.frames) * J);
  s.marker_positions.resize(static_cast<size_t>(s.frames) * K);
  s.valid.assign(static_cast<size_t>(s.frames), 0);
  s.num_visible.assign(static_cast<size_t>(s.frames), 0);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> out;
  batch = std::max(1, batch);
  for (int f0 = 0; f0 < s.frames; f0 += batch) {
    const int n = std::min(batch, s.frames - f0);
    const size_t off = static_cast<size_t>(f0) * K;
    model.solve_batch(take.positions.data() + off, take.visible.data() + off, n, out, ws, options);
    for (int i = 0; i < n; ++i) {
      const int f = f0 + i;
      const auto& o = out[i];
      s.valid[f] = o.valid ? 1 : 0;
      s.num_visible[f] = o.num_visible;
      if (!o.valid) ++s.invalid_frames;
      std::copy(o.joints.begin(), o.joints.end(), s.joint_positions.begin() + static_cast<size_t>(f) * J);
      std::copy(o.joint_rotations.begin(), o.joint_rotations.end(), s.joint_rotations.begin() + static_cast<size_t>(f) * J);
      std::copy(o.markers.begin(), o.markers.end(), s.marker_positions.begin() + static_cast<size_t>(f) * K);
    }
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::vector<Vec3> model_rest_joints(const SolverModel& model) {
  const Json& extra = model.card().extra;
  if (!extra.contains("rest_joints"))
    throw Error("solve: the model card has no rest_joints (J x 3) under extra: cannot build the BVH skeleton");
  return card_rest_joints(model.card());
}

Skeleton solved_skeleton(const SolverModel& model, const TakeSolution& s) {
  const auto& c = model.config();
  const auto rest = model_rest_joints(model);
  const int J = model.num_joints();
  Skeleton sk;
  std::vector<double> lengths;
  for (int j = 0; j < J; ++j) {
    const int p = c.parents[j];
    if (p < 0) {
      sk.add_joint(c.joint_names[j], -1, Vec3::Zero());
      continue;
    }
    const Vec3 d = rest[j] - rest[p];
    lengths.clear();
    for (int f = 0; f < s.frames; ++f)
      if (s.valid[f])
        lengths.push_back((s.joint_positions[static_cast<size_t>(f) * J + j] -
                           s.joint_positions[static_cast<size_t>(f) * J + p]).norm());
    double len = d.norm();
    if (!lengths.empty()) {
      auto mid = lengths.begin() + static_cast<std::ptrdiff_t>(lengths.size() / 2);
      std::nth_element(lengths.begin(), mid, lengths.end());
      len = *mid;
    }
    const Vec3 off = d.norm() > 1e-9 ? Vec3(d.normalized() * len) : Vec3::Zero();
    sk.add_joint(c.joint_names[j], p, off);
  }
  return sk;
}

Motion solved_motion(const Skeleton& sk, const TakeSolution& s) {
  const int J = s.joints;
  if (sk.size() != J) throw Error("solve: skeleton and solution differ in joint count");
  int first = -1;
  for (int f = 0; f < s.frames; ++f)
    if (s.valid[f]) {
      first = f;
      break;
    }
  if (first < 0) throw Error("solve: no frame has a usable marker (nothing to write)");
  Motion m = Motion::identity(s.frames, J, s.fps);
  int src = first;
  for (int f = 0; f < s.frames; ++f) {
    if (s.valid[f]) src = f;
    const size_t o = static_cast<size_t>(src) * J;
    local_from_world(sk, std::span<const Quat>(s.joint_rotations.data() + o, J),
                     std::span<Quat>(m.local_rotations.data() + static_cast<size_t>(f) * J, J));
    m.root_positions[f] = s.joint_positions[o];
  }
  return m;
}

Json solution_metrics(const SolverModel& model, const Take& take, const TakeSolution& s) {
  const int J = s.joints, K = s.markers;
  if (take.gt_joints.empty()) return Json::object();
  MetricsAccumulator acc(model.config().parents);
  std::vector<Mat3> rp(J);
  for (int f = 0; f < s.frames; ++f) {
    if (!s.valid[f]) continue;
    for (int j = 0; j < J; ++j) rp[j] = s.joint_rotations[static_cast<size_t>(f) * J + j].toRotationMatrix();
    acc.add_frame(&s.joint_positions[static_cast<size_t>(f) * J], &take.gt_joints[static_cast<size_t>(f) * J], rp.data(),
                  &take.gt_rotations[static_cast<size_t>(f) * J],
                  take.gt_markers.empty() ? nullptr : &s.marker_positions[static_cast<size_t>(f) * K],
                  take.gt_markers.empty() ? nullptr : &take.gt_markers[static_cast<size_t>(f) * K],
                  &take.visible[static_cast<size_t>(f) * K], K);
  }
  return acc.result().to_json();
}

namespace {
double input_visible_fraction(const Take& t) {
  if (t.visible.empty()) return 0.0;
  std::int64_t n = 0;
  for (auto v : t.visible) n += v ? 1 : 0;
  return static_cast<double>(n) / static_cast<double>(t.visible.size());
}
double r6(double v) { return std::round(v * 1e6) / 1e6; }
}  // namespace

Json solution_json(const SolverModel& model, const Take& take, const TakeSolution& s) {
  const auto& c = model.config();
  const int J = s.joints, K = s.markers;
  Json joints = Json::array(), rots = Json::array(), markers = Json::array(), valid = Json::array(),
       flagged = Json::array(), input = Json::array();
  const bool have_input = take.frames == s.frames && take.markers == K &&
                          take.positions.size() == static_cast<size_t>(s.frames) * K;
  for (int f = 0; f < s.frames; ++f) {
    Json jf = Json::array(), rf = Json::array(), mf = Json::array();
    for (int j = 0; j < J; ++j) {
      const Vec3& p = s.joint_positions[static_cast<size_t>(f) * J + j];
      const Quat& q = s.joint_rotations[static_cast<size_t>(f) * J + j];
      jf.push_back({r6(p.x()), r6(p.y()), r6(p.z())});
      rf.push_back({r6(q.w()), r6(q.x()), r6(q.y()), r6(q.z())});
    }
    for (int k = 0; k < K; ++k) {
      const Vec3& p = s.marker_positions[static_cast<size_t>(f) * K + k];
      mf.push_back({r6(p.x()), r6(p.y()), r6(p.z())});
    }
    if (have_input) {
      Json inf = Json::array();
      for (int k = 0; k < K; ++k) {
        const size_t i = static_cast<size_t>(f) * K + k;
        const Vec3f& p = take.positions[i];
        if (take.visible[i])
          inf.push_back({r6(p.x()), r6(p.y()), r6(p.z())});
        else
          inf.push_back(nullptr);
      }
      input.push_back(std::move(inf));
    }
    joints.push_back(std::move(jf));
    rots.push_back(std::move(rf));
    markers.push_back(std::move(mf));
    valid.push_back(s.valid[f] != 0);
    if (!s.valid[f]) flagged.push_back(f);
  }
  Json j;
  j["format"] = "openmocap-solve";
  j["version"] = 1;
  j["source"] = take.source;
  j["input_format"] = take.format;
  j["model"] = Json{{"layout", c.layout}, {"width", c.width}, {"depth", c.depth}, {"rot_depth", c.rot_depth},
                    {"mirror_average", s.mirror_average}, {"mirror_rotation", s.mirror_rotation},
                    {"segment_refine", s.segment_refine}};
  j["fps"] = s.fps;
  j["frames"] = s.frames;
  j["joint_names"] = c.joint_names;
  j["parents"] = c.parents;
  j["marker_names"] = c.marker_names;
  j["labels"] = Json{{"missing", take.labels.missing}, {"extra", take.labels.extra}};
  j["input_visible_fraction"] = input_visible_fraction(take);
  j["invalid_frames"] = s.invalid_frames;
  j["flagged_frames"] = flagged;
  j["valid"] = valid;
  j["num_visible"] = s.num_visible;
  j["joints"] = std::move(joints);
  j["rotations"] = std::move(rots);
  j["markers"] = std::move(markers);
  if (have_input) j["input_markers"] = std::move(input);
  j["seconds"] = s.seconds;
  const Json m = solution_metrics(model, take, s);
  if (!m.empty()) j["metrics"] = m;
  return j;
}

NpzArchive solution_npz(const SolverModel& model, const Take& take, const TakeSolution& s) {
  const auto& c = model.config();
  const size_t F = static_cast<size_t>(s.frames), J = static_cast<size_t>(s.joints), K = static_cast<size_t>(s.markers);
  std::vector<float> jt(F * J * 3), jr(F * J * 9), jq(F * J * 4), mf(F * K * 3);
  for (size_t i = 0; i < F * J; ++i) {
    const Vec3& p = s.joint_positions[i];
    const Quat& q = s.joint_rotations[i];
    const Mat3 R = q.toRotationMatrix();
    for (int a = 0; a < 3; ++a) jt[i * 3 + a] = static_cast<float>(p[a]);
    for (int r = 0; r < 3; ++r)
      for (int x = 0; x < 3; ++x) jr[i * 9 + r * 3 + x] = static_cast<float>(R(r, x));
    jq[i * 4] = static_cast<float>(q.w());
    jq[i * 4 + 1] = static_cast<float>(q.x());
    jq[i * 4 + 2] = static_cast<float>(q.y());
    jq[i * 4 + 3] = static_cast<float>(q.z());
  }
  for (size_t i = 0; i < F * K; ++i)
    for (int a = 0; a < 3; ++a) mf[i * 3 + a] = static_cast<float>(s.marker_positions[i][a]);
  std::vector<std::int32_t> parents(c.parents.begin(), c.parents.end());
  NpzArchive z;
  z["J_t"] = NpyArray::from_floats({F, J, 3}, jt.data());
  z["J_R"] = NpyArray::from_floats({F, J, 3, 3}, jr.data());
  z["J_quat"] = NpyArray::from_floats({F, J, 4}, jq.data());
  z["M_filled"] = NpyArray::from_floats({F, K, 3}, mf.data());
  z["visible"] = NpyArray::from_uint8({F, K}, take.visible.data());
  z["valid"] = NpyArray::from_uint8({F}, s.valid.data());
  z["joint_names"] = NpyArray::from_strings({J}, c.joint_names);
  z["marker_names"] = NpyArray::from_strings({K}, c.marker_names);
  z["parents"] = NpyArray::from_int32({J}, parents.data());
  z["fps"] = NpyArray::scalar(static_cast<float>(s.fps));
  return z;
}

}  // namespace omc
