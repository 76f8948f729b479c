// A real take against its reference ASF/AMC solve (compare/real_take.hpp).
#include "openmocap/compare/real_take.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include <Eigen/Eigenvalues>

#include "openmocap/core/error.hpp"
#include "openmocap/core/json_number.hpp"
#include "openmocap/io/asf_amc.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/joint_names.hpp"
#include "openmocap/skeleton/kinematics.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double angle_deg(const Quat& q) {
  const double w = std::min(1.0, std::abs(q.normalized().w()));
  return 2.0 * std::acos(w) * 180.0 / M_PI;
}

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

/// Gauss-Newton on |R (h + Q o) + t - c|^2 over the turn R, t and o.
void refine_alignment(const std::vector<Vec3>& h, const std::vector<Quat>& q, const std::vector<Vec3>& c,
                      RigidTransform& T, Vec3& o) {
  for (int iter = 0; iter < 20; ++iter) {
    Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Zero();
    Eigen::Matrix<double, 9, 1> b = Eigen::Matrix<double, 9, 1>::Zero();
    for (size_t i = 0; i < h.size(); ++i) {
      const Vec3 rp = T.R * (h[i] + q[i] * o);
      Eigen::Matrix<double, 3, 9> Ji;
      Ji << -skew(rp), Mat3::Identity(), T.R * q[i].toRotationMatrix();
      A += Ji.transpose() * Ji;
      b -= Ji.transpose() * (rp + T.t - c[i]);
    }
    const Eigen::Matrix<double, 9, 1> d = A.colPivHouseholderQr().solve(b);
    const Vec3 w = d.head<3>();
    if (w.norm() > 0) T.R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * T.R;
    T.t += d.segment<3>(3);
    o += d.tail<3>();
    if (d.norm() < 1e-12) break;
  }
}

int find_joint(const Skeleton& sk, const std::string& name) {
  for (int j = 0; j < sk.size(); ++j)
    if (sk.name(j) == name) return j;
  return -1;
}

}  // namespace

RigidTransform align_reference_world(std::span<const Vec3> hips, std::span<const Quat> hips_rot,
                                     std::span<const Vec3> centroid, std::span<const std::uint8_t> ok, double* rms,
                                     Vec3* offset) {
  if (hips.size() != hips_rot.size() || hips.size() != centroid.size() || hips.size() != ok.size())
    throw Error("real take alignment: track sizes differ");
  std::vector<Vec3> h, c;
  std::vector<Quat> q;
  for (size_t i = 0; i < hips.size(); ++i)
    if (ok[i] && centroid[i].allFinite() && hips[i].allFinite()) {
      h.push_back(hips[i]);
      q.push_back(hips_rot[i]);
      c.push_back(centroid[i]);
    }
  if (h.size() < 3)
    throw Error(fmt::format("real take alignment: {} usable frames (every root marker seen), need at least 3", h.size()));
  // A track that stays on a line leaves the turn about that line open.
  Vec3 mean = Vec3::Zero();
  for (const auto& p : h) mean += p / static_cast<double>(h.size());
  Mat3 cov = Mat3::Zero();
  for (const auto& p : h) cov += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(cov / static_cast<double>(h.size()));
  if (std::sqrt(std::max(0.0, es.eigenvalues()(1))) < 0.01)
    throw Error("real take alignment: the root track does not span a plane (spread under 1 cm across its main "
                "direction): the turn between the worlds is undetermined");
  // Kabsch of the tracks first (the offset is small against the path).
  RigidTransform T = kabsch(h, c).transform;
  Vec3 o = Vec3::Zero();
  refine_alignment(h, q, c, T, o);
  double ss = 0;
  for (size_t i = 0; i < h.size(); ++i) ss += (T * (h[i] + q[i] * o) - c[i]).squaredNorm();
  if (rms) *rms = std::sqrt(ss / static_cast<double>(h.size()));
  if (offset) *offset = o;
  return T;
}

std::pair<fs::path, fs::path> parse_reference_spec(const std::string& spec) {
  const auto c = spec.find(':');
  auto ends = [](const std::string& s, const char* e) {
    const std::string x(e);
    if (s.size() < x.size()) return false;
    std::string tail = s.substr(s.size() - x.size());
    std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char ch) { return std::tolower(ch); });
    return tail == x;
  };
  if (c == std::string::npos || spec.find(':', c + 1) != std::string::npos || !ends(spec.substr(0, c), ".asf") ||
      !ends(spec.substr(c + 1), ".amc"))
    throw Error(fmt::format("compare: --reference '{}': expected SKELETON.asf:MOTION.amc", spec));
  return {fs::path(spec.substr(0, c)), fs::path(spec.substr(c + 1))};
}

RealTake make_real_take(const Take& take, const MotionFile& ref, const SolverConfig& config,
                        const std::string& reference_file, const RealTakeOptions& options) {
  const std::string where = take.source + " against " + reference_file;
  if (take.frames != ref.motion.frames)
    throw Error(fmt::format("compare: {}: the take has {} frames, the reference {} (they must be the same take, "
                            "frame for frame)",
                            where, take.frames, ref.motion.frames));
  if (take.markers != config.num_markers() || take.positions.size() != static_cast<size_t>(take.frames) * take.markers)
    throw Error(fmt::format("compare: {}: the take is not in the model's layout", where));
  RealTake r;
  r.take_file = take.source;
  r.reference_file = reference_file;
  r.fps = take.fps;
  r.markers = take.markers;
  r.frames = options.max_frames > 0 ? std::min(options.max_frames, take.frames) : take.frames;
  if (r.frames <= 0) throw Error(fmt::format("compare: {}: no frame", where));
  const size_t n = static_cast<size_t>(r.frames) * r.markers;
  r.positions.assign(take.positions.begin(), take.positions.begin() + n);
  r.visible.assign(take.visible.begin(), take.visible.begin() + n);
  r.unknown_labels = take.labels.unknown;

  // Joints by canonical name (the reader gives the ASF skeleton canonical names).
  const std::vector<std::string> canon = canonical_joint_names(config.joint_names);
  const int J = config.num_joints();
  std::vector<int> children(J, 0);
  for (int p : config.parents)
    if (p >= 0) ++children[p];
  for (int j = 0; j < J; ++j) {
    const int a = find_joint(ref.skeleton, canon[j]);
    if (a < 0) {
      r.missing_joints.push_back(config.joint_names[j]);
      continue;
    }
    r.model_joints.push_back(j);
    r.joint_names.push_back(config.joint_names[j]);
    r.reference_joints.push_back(a);
    r.leaf.push_back(children[j] == 0);
  }
  if (r.model_joints.empty())
    throw Error(fmt::format("compare: {}: no model joint has a counterpart in the reference skeleton (model: {}; "
                            "reference: {})",
                            where, fmt::join(config.joint_names, ", "), fmt::join(ref.original_names, ", ")));

  // Markers riding on the root: the layout segments that start at it.
  int root = 0;
  for (int j = 0; j < J; ++j)
    if (config.parents[j] < 0) root = j;
  const MarkerLayout layout = MarkerLayout::builtin(config.layout);
  std::vector<int> pelvis;
  for (int k = 0; k < r.markers; ++k) {
    const auto i = layout.find(config.marker_names[k]);
    if (i && !layout.marker(*i).segments.empty() && layout.marker(*i).segments.front() == config.joint_names[root])
      pelvis.push_back(k);
  }
  if (pelvis.size() < 3)
    throw Error(fmt::format("compare: {}: layout {} has {} markers on the root joint {}, the world alignment needs 3",
                            where, config.layout, pelvis.size(), config.joint_names[root]));
  const int ref_root = find_joint(ref.skeleton, canon[root]);
  if (ref_root < 0)
    throw Error(fmt::format("compare: {}: the reference skeleton has no {} (the root)", where, canon[root]));

  // Reference FK over the whole take: the alignment uses every frame.
  const int F = take.frames, M = static_cast<int>(r.model_joints.size());
  std::vector<Pose> poses(r.frames);
  std::vector<Vec3> hips(F), cen(F);
  std::vector<Quat> hips_rot(F);
  std::vector<std::uint8_t> ok(F);
  Pose pose;
  const size_t K = static_cast<size_t>(take.markers);
  for (int f = 0; f < F; ++f) {
    forward_kinematics(ref.skeleton, ref.motion, f, pose);
    hips[f] = pose.positions[ref_root];
    hips_rot[f] = pose.rotations[ref_root];
    Vec3 c = Vec3::Zero();
    bool all = true;
    for (int k : pelvis) {
      all = all && take.visible[f * K + k] && take.positions[f * K + k].allFinite();
      if (all) c += take.positions[f * K + k].cast<double>() / static_cast<double>(pelvis.size());
    }
    ok[f] = all;
    cen[f] = all ? c : Vec3::Zero();
    if (f < r.frames) poses[f] = pose;
  }
  try {
    r.reference_to_take = align_reference_world(hips, hips_rot, cen, ok, &r.alignment_rms_m, &r.centroid_offset);
  } catch (const Error& e) {
    throw Error(fmt::format("compare: {}: {}", where, e.what()));
  }
  r.alignment_frames = static_cast<int>(std::count(ok.begin(), ok.end(), 1));
  const RigidTransform& T = r.reference_to_take;
  const Quat Rq(T.R);
  r.ref_positions.resize(static_cast<size_t>(r.frames) * M);
  r.ref_rotations.resize(r.ref_positions.size());
  r.ref_root.resize(r.frames);
  for (int f = 0; f < r.frames; ++f) {
    for (int m = 0; m < M; ++m) {
      const int a = r.reference_joints[m];
      r.ref_positions[static_cast<size_t>(f) * M + m] = T * poses[f].positions[a];
      r.ref_rotations[static_cast<size_t>(f) * M + m] = (Rq * poses[f].rotations[a]).normalized();
    }
    r.ref_root[f] = (Rq * poses[f].rotations[ref_root]).normalized();
  }
  return r;
}

RealTake load_real_take(const fs::path& take_path, const fs::path& asf, const fs::path& amc,
                        const SolverConfig& config, const RealTakeOptions& options) {
  for (const auto& p : {take_path, asf, amc})
    if (!fs::is_regular_file(p)) throw Error::in_file(p.string(), "compare --real-take: no such file");
  const Take take = read_take(take_path, config, options.read);
  MotionFile ref;
  try {
    ref = read_asf_amc(asf, amc);
  } catch (const Error& e) {
    const std::string what = e.what();
    // Reader errors name their file already; a bare one gets both.
    if (what.find(asf.string()) != std::string::npos || what.find(amc.string()) != std::string::npos) throw;
    throw Error(fmt::format("compare: {} + {}: {}", asf.string(), amc.string(), what));
  }
  return make_real_take(take, ref, config, asf.string() + ":" + amc.string(), options);
}

// --- scores -----------------------------------------------------------------

void RealTakeScore::add_frame(int f, std::span<const Vec3> joints, std::span<const Quat> rotations) {
  const RealTake& t = *take_;
  const size_t M = t.model_joints.size();
  if (f < 0 || f >= t.frames) throw Error(fmt::format("real take score: frame {} out of range", f));
  const Mat3 root_t = t.ref_root[f].toRotationMatrix().transpose();
  for (size_t m = 0; m < M; ++m) {
    const int j = t.model_joints[m];
    if (static_cast<size_t>(j) >= joints.size() || static_cast<size_t>(j) >= rotations.size())
      throw Error("real take score: fewer joints than the model's");
    const size_t q = static_cast<size_t>(f) * M + m;
    err_root_.push_back(root_t * (joints[j] - t.ref_positions[q]));
    rot_res_.push_back(t.ref_rotations[q].conjugate() * rotations[j].normalized());
  }
  frames_.push_back(f);
}

RealTakeScore::Result RealTakeScore::result() const {
  const RealTake& t = *take_;
  const size_t M = t.model_joints.size(), F = frames_.size();
  Result r;
  r.frames = static_cast<int>(F);
  r.offset_cm.assign(M, NAN);
  r.rotation_offset_deg.assign(M, NAN);
  if (F == 0) return r;
  double raw = 0, free = 0, joe = 0;
  std::int64_t joe_n = 0;
  for (size_t m = 0; m < M; ++m) {
    Vec3 o = Vec3::Zero();
    Eigen::Vector4d qs = Eigen::Vector4d::Zero();
    const Quat& q0 = rot_res_[m];
    for (size_t i = 0; i < F; ++i) {
      o += err_root_[i * M + m] / static_cast<double>(F);
      const Quat& q = rot_res_[i * M + m];
      qs += (q.coeffs().dot(q0.coeffs()) < 0 ? -1.0 : 1.0) * q.coeffs();
    }
    const Quat C = Quat(qs(3), qs(0), qs(1), qs(2)).normalized();  // coeffs() is (x, y, z, w)
    r.offset_cm[m] = o.norm() * 100;
    r.rotation_offset_deg[m] = angle_deg(C);
    for (size_t i = 0; i < F; ++i) {
      raw += err_root_[i * M + m].norm();
      free += (err_root_[i * M + m] - o).norm();
      if (!t.leaf[m]) {
        joe += angle_deg(C.conjugate() * rot_res_[i * M + m]);
        ++joe_n;
      }
    }
  }
  r.jpe_cm = raw / static_cast<double>(F * M) * 100;
  r.jpe_offset_free_cm = free / static_cast<double>(F * M) * 100;
  if (joe_n) r.joe_offset_free_deg = joe / static_cast<double>(joe_n);
  return r;
}

Json RealTakeScore::Result::to_json(const RealTake& take) const {
  Json joints = Json::array();
  for (size_t m = 0; m < take.joint_names.size() && m < offset_cm.size(); ++m)
    joints.push_back(Json{{"name", take.joint_names[m]},
                          {"offset_cm", json_number_or_null(offset_cm[m])},
                          {"rotation_offset_deg",
                           take.leaf[m] ? Json() : json_number_or_null(rotation_offset_deg[m])}});
  return Json{{"frames", frames},
              {"jpe_cm", json_number_or_null(jpe_cm)},
              {"jpe_offset_free_cm", json_number_or_null(jpe_offset_free_cm)},
              {"joe_offset_free_deg", json_number_or_null(joe_offset_free_deg)},
              {"joints", joints}};
}

// --- methods ----------------------------------------------------------------

namespace {

std::string config_key(const SolverConfig& c) {
  return c.layout + "|" + fmt::format("{}", fmt::join(c.marker_names, ",")) + "|" +
         fmt::format("{}", fmt::join(c.joint_names, ","));
}

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

Json run_real_take_comparison(const RealTakeCompareOptions& o) {
  const auto t_start = Clock::now();
  for (const auto& p : {o.take, o.asf, o.amc})
    if (!fs::is_regular_file(p)) throw Error::in_file(p.string(), "compare --real-take: no such file");
  if (o.window < 0) throw Error("compare: --window must be >= 0");
  const std::vector<MethodSpec> specs = parse_method_specs(o.solvers);
  std::map<std::string, RealTake> takes;
  const RealTake* first = nullptr;
  Json methods = Json::array(), skipped = Json::array();
  std::vector<SolverModel::Output> out;
  for (const auto& s : specs) {
    if (find_method_kind(s.kind, s.text).needs_ground_truth) {
      skipped.push_back(Json{{"label", s.label},
                             {"reason", fmt::format("{} calibrates its subject from our body's ground truth, which a "
                                                    "real take does not have (use ik-markers)",
                                                    s.kind)}});
      if (o.log) o.log(fmt::format("compare: {} skipped: needs ground truth", s.label));
      continue;
    }
    const auto t_load = Clock::now();
    // Without a shard, neighbour-fill calibrates its subject from the markers.
    std::unique_ptr<CompareMethod> method = make_method(s, o.methods);
    const double load_s = seconds_since(t_load);
    const SolverConfig& cfg = method->config();
    const std::string key = config_key(cfg);
    auto hit = takes.find(key);
    if (hit == takes.end())
      hit = takes.emplace(key, load_real_take(o.take, o.asf, o.amc, cfg, o.take_options)).first;
    const RealTake& t = hit->second;
    if (!first) first = &t;
    const int K = t.markers, W = o.window > 0 ? o.window : t.frames;
    RealTakeScore score(t);
    std::int64_t invalid = 0, excluded = 0;
    double solve_s = 0, setup_s = 0;
    for (int w0 = 0; w0 < t.frames; w0 += W) {
      MethodInput in;
      in.shard_file = fmt::format("{}#{}", t.take_file, w0);
      in.condition = "real";
      in.first_frame = w0;
      in.frames = std::min(W, t.frames - w0);
      in.markers = K;
      in.positions = t.positions.data() + static_cast<size_t>(w0) * K;
      in.visible = t.visible.data() + static_cast<size_t>(w0) * K;
      in.fps = t.fps;
      auto t0 = Clock::now();
      method->prepare(in);
      setup_s += seconds_since(t0);
      t0 = Clock::now();
      method->solve(in, out);
      const double inner = method->last_solve_setup_seconds();
      solve_s += seconds_since(t0) - inner;
      setup_s += inner;
      if (static_cast<int>(out.size()) != in.frames)
        throw Error(fmt::format("compare: method '{}' returned {} frames for {}", s.label, out.size(), in.frames));
      for (int i = 0; i < in.frames; ++i) {
        const int f = w0 + i;
        bool seen = false;
        for (int k = 0; k < K && !seen; ++k) seen = t.visible[static_cast<size_t>(f) * K + k] != 0;
        if (!seen) {
          ++excluded;
          continue;
        }
        if (!out[i].valid) {
          ++invalid;
          continue;
        }
        score.add_frame(f, out[i].joints, out[i].joint_rotations);
      }
    }
    const RealTakeScore::Result res = score.result();
    Json m = res.to_json(t);
    m["label"] = s.label;
    m["kind"] = s.kind;
    m["arg"] = s.arg;
    m["info"] = method->info();
    m["invalid_frames"] = invalid;
    m["excluded_frames"] = excluded;
    m["load_seconds"] = load_s;
    m["setup_seconds"] = setup_s;
    m["solve_seconds"] = solve_s;
    methods.push_back(m);
    if (o.log)
      o.log(fmt::format("compare: {} on {} frames: JPE {:.2f} cm, offset-free {:.2f} cm, offset-free JOE {:.2f} deg",
                        s.label, res.frames, res.jpe_cm, res.jpe_offset_free_cm, res.joe_offset_free_deg));
  }
  Json take = Json::object();
  if (first) {
    const RealTake& t = *first;
    std::int64_t hidden = 0;
    for (auto v : t.visible) hidden += v ? 0 : 1;
    const Mat3& R = t.reference_to_take.R;
    Json rm = Json::array();
    for (int a = 0; a < 3; ++a) rm.push_back(Json::array({R(a, 0), R(a, 1), R(a, 2)}));
    // Turn about the take's up axis (Z), for the reader.
    const double yaw = std::atan2(R(1, 0), R(0, 0)) * 180 / M_PI;
    take = Json{{"file", t.take_file},
                {"reference", t.reference_file},
                {"frames", t.frames},
                {"fps", t.fps},
                {"markers", t.markers},
                {"hidden_fraction", t.visible.empty() ? 0.0 : static_cast<double>(hidden) / t.visible.size()},
                {"joints", t.joint_names},
                {"missing_joints", t.missing_joints},
                {"unknown_labels", t.unknown_labels},
                {"alignment",
                 Json{{"rule", "Kabsch of the reference root track onto the root markers' centroid track, "
                               "translation fitted jointly with the centroid's offset in the root frame"},
                      {"R", rm},
                      {"yaw_deg", yaw},
                      {"t_m", Json::array({t.reference_to_take.t.x(), t.reference_to_take.t.y(),
                                           t.reference_to_take.t.z()})},
                      {"centroid_offset_m",
                       Json::array({t.centroid_offset.x(), t.centroid_offset.y(), t.centroid_offset.z()})},
                      {"rms_m", t.alignment_rms_m},
                      {"frames", t.alignment_frames}}}};
  }
  return Json{{"format", "openmocap-compare-real-take"},
              {"version", 1},
              {"command", o.command},
              {"take", take},
              {"window", o.window},
              {"max_frames", o.take_options.max_frames},
              {"methods", methods},
              {"skipped", skipped},
              {"seconds", seconds_since(t_start)}};
}

// --- markdown ---------------------------------------------------------------

std::string real_take_markdown(const Json& r) {
  const Json& t = r["take"];
  std::string md = "### Real take against its reference solve (`openmocap compare --real-take`)\n\n";
  md += "<!-- generated by openmocap compare --real-take (format openmocap-compare-real-take, version 1): rerun the "
        "command to regenerate -->\n\n";
  md += "Command:\n\n```\n" + r.value("command", std::string()) + "\n```\n\n";
  if (t.is_object() && t.contains("file")) {
    const Json& a = t["alignment"];
    md += fmt::format(
        "Take `{}` against the reference `{}`: {} frames at {} Hz, {} markers, {:.2f} % of the samples hidden; {} "
        "mapped joints{}. Reference world -> take world (Kabsch of the root track onto the root markers' "
        "centroid, {} frames): a turn of {:.2f} deg about Z, t = ({:.4f}, {:.4f}, {:.4f}) m, rms {:.4f} m.\n\n",
        t["file"].get<std::string>(), t["reference"].get<std::string>(), t["frames"].get<int>(),
        t["fps"].get<double>(), t["markers"].get<int>(), 100 * t["hidden_fraction"].get<double>(),
        t["joints"].size(),
        t["missing_joints"].empty()
            ? std::string()
            : fmt::format(" (no ASF counterpart: {})", fmt::join(t["missing_joints"].get<std::vector<std::string>>(), ", ")),
        a["frames"].get<int>(), a["yaw_deg"].get<double>(), a["t_m"][0].get<double>(), a["t_m"][1].get<double>(),
        a["t_m"][2].get<double>(), a["rms_m"].get<double>());
  }
  md += "JPE: mean joint position error over the mapped joints, world frame, no alignment beyond the world turn. "
        "Offset-free: each joint's constant offset (its mean error in the reference Hips frame over these frames) "
        "removed first, since ASF joint centres differ from our bodies'; JOE likewise after each joint's constant "
        "rotation offset (non-leaf joints). Offsets are fitted on the scored frames.\n\n";
  md += "| method | JPE (cm) | offset-free JPE (cm) | offset-free JOE (deg) | frames | invalid frames |\n"
        "|---|---|---|---|---|---|\n";
  for (const auto& m : r["methods"])
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", m["label"].get<std::string>(),
                      format_json_number(m["jpe_cm"]), format_json_number(m["jpe_offset_free_cm"]),
                      format_json_number(m["joe_offset_free_deg"]), m["frames"].get<int>(),
                      m["invalid_frames"].get<std::int64_t>());
  if (!r["skipped"].empty()) {
    md += "\nSkipped:\n";
    for (const auto& s : r["skipped"])
      md += fmt::format("- {}: {}\n", s["label"].get<std::string>(), s["reason"].get<std::string>());
  }
  for (const auto& m : r["methods"])
    if (m["kind"] == "neighbour-fill") {
      md += "\nneighbour-fill rows: the subject of the fill is calibrated from the take's markers (its card's "
            "ground-truth subject does not exist for a real take).\n";
      break;
    }
  return md;
}

std::string splice_marked(const std::string& doc, const std::string& fragment, const std::string& begin,
                          const std::string& end) {
  std::string block = begin + "\n" + fragment;
  if (block.back() != '\n') block.push_back('\n');
  block += end + "\n";
  const size_t b = doc.find(begin);
  if (b == std::string::npos) {
    if (doc.empty()) return block;
    return doc + (doc.back() == '\n' ? "\n" : "\n\n") + block;
  }
  const size_t e = doc.find(end, b + begin.size());
  if (e == std::string::npos) throw Error(fmt::format("the document has '{}' but no '{}' after it", begin, end));
  size_t after = e + end.size();
  if (after < doc.size() && doc[after] == '\n') ++after;
  return doc.substr(0, b) + block + doc.substr(after);
}

}  // namespace omc
