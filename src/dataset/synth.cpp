#include "openmocap/dataset/synth.hpp"

#include <fmt/format.h>
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "openmocap/body/skinning.hpp"
#include "openmocap/capture/camera_rig.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/parallel.hpp"
#include "openmocap/core/progress.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/skeleton/retarget.hpp"

namespace omc {

namespace fs = std::filesystem;

namespace {

std::string lower_ext(const fs::path& p) {
  auto e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

struct Worker {
  std::unique_ptr<Raycaster> raycaster;
  SkinWorkspace ws;
  Pose pose;
  std::vector<Vec3> marker_pos;
};

struct BuiltBody {
  std::shared_ptr<const BodyInstance> instance;
  std::vector<AttachedMarker> markers;
};

}  // namespace

std::vector<fs::path> collect_motion_files(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> out;
  for (const auto& in : inputs) {
    if (!fs::exists(in)) throw Error::in_file(in.string(), "motion path does not exist");
    if (fs::is_directory(in)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::recursive_directory_iterator(in)) {
        if (!e.is_regular_file()) continue;
        const auto ext = lower_ext(e.path());
        if (ext == ".bvh" || ext == ".amc") found.push_back(e.path());
      }
      if (found.empty()) throw Error::in_file(in.string(), "folder holds no .bvh or .amc motion");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else {
      const auto ext = lower_ext(in);
      if (ext != ".bvh" && ext != ".amc")
        throw Error::in_file(in.string(), "not a motion file (expected .bvh, or .amc with its .asf beside it)");
      out.push_back(in);
    }
  }
  if (out.empty()) throw Error("synth: no motion given");
  return out;
}

namespace {

// The motion frame (0-based) that a 1-based line of a BVH or AMC file
// holds, or -1: BVH frames follow the "Frame Time:" line; an AMC frame
// starts at a line holding only its (1-based) frame number.
std::int64_t frame_of_line(const fs::path& file, std::int64_t line) {
  const std::string text = read_file(file);
  const auto lines = split_lines(text);
  if (line < 1 || line > static_cast<std::int64_t>(lines.size())) return -1;
  auto trim = [](std::string_view v) {
    while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front()))) v.remove_prefix(1);
    while (!v.empty() && std::isspace(static_cast<unsigned char>(v.back()))) v.remove_suffix(1);
    return v;
  };
  if (lower_ext(file) == ".bvh") {
    for (std::int64_t i = 0; i < line; ++i)
      if (trim(lines[size_t(i)]).rfind("Frame Time", 0) == 0) return line - (i + 1) - 1;
    return -1;
  }
  for (std::int64_t i = line - 1; i >= 0; --i) {
    const auto v = trim(lines[size_t(i)]);
    if (!v.empty() && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return std::stoll(std::string(v)) - 1;
  }
  return -1;
}

}  // namespace

MotionFile read_capture_motion(const fs::path& file, int max_frames, int* first_frame) {
  MotionFile mf;
  try {
    mf = read_motion(file);
  } catch (const Error& e) {
    // The readers reject NaN at the line; name the frame too.
    if (!e.line() || e.message().find("finite") == std::string::npos) throw;
    const auto frame = frame_of_line(file, *e.line());
    if (frame < 0) throw;
    throw Error::at_line(e.file(), *e.line(),
                         fmt::format("{} (NaN or infinity in motion frame {}, 0-based)", e.message(), frame));
  }
  const int first = std::min(mf.reference_frames, mf.motion.frames);
  const int avail = mf.motion.frames - first;
  const int n = max_frames > 0 ? std::min(max_frames, avail) : avail;
  if (n <= 0) throw Error::in_file(file.string(), "motion has no capture frame");
  const int J = mf.motion.joints;
  for (int f = first; f < first + n; ++f) {
    const Vec3& r = mf.motion.root_positions[static_cast<size_t>(f)];
    if (!r.allFinite())
      throw Error::in_file(file.string(), fmt::format("motion has a non-finite (NaN) root position at frame {} "
                                                      "(0-based, of {} frames)",
                                                      f, mf.motion.frames));
    for (int j = 0; j < J; ++j)
      if (!mf.motion.rotation(f, j).coeffs().allFinite())
        throw Error::in_file(file.string(), fmt::format("motion has a non-finite (NaN) rotation at frame {} (0-based), "
                                                        "joint {}",
                                                        f, mf.skeleton.name(j)));
  }
  if (first != 0 || n != mf.motion.frames) {
    Motion m;
    m.fps = mf.motion.fps;
    m.frames = n;
    m.joints = J;
    m.local_rotations.assign(mf.motion.local_rotations.begin() + std::ptrdiff_t(first) * J,
                             mf.motion.local_rotations.begin() + std::ptrdiff_t(first + n) * J);
    m.root_positions.assign(mf.motion.root_positions.begin() + first, mf.motion.root_positions.begin() + first + n);
    mf.motion = std::move(m);
  }
  if (first_frame) *first_frame = first;
  return mf;
}

Motion retarget_onto_body(const MotionFile& mf, const BodyInstance& body, RetargetSummary* summary) {
  RetargetOptions ro;
  ro.target_rest_root_height = body.rest_joints.at(0).z();
  return retarget(mf.motion, mf.skeleton, body.skeleton, ro, summary);
}

Json synth_settings_json(const SynthOptions& o) {
  const auto& c = o.corruption;
  const auto& v = o.visibility;
  return {{"body", to_string(o.body)},
          {"layout", o.layout},
          {"rig", o.rig},
          {"raycaster", to_string(o.raycaster)},
          {"shapes_per_split", o.shapes},
          {"seed", o.seed},
          {"max_frames", o.max_frames},
          {"val_fraction", o.splits.val_fraction},
          {"test_fraction", o.splits.test_fraction},
          {"split_seed", o.splits.split_seed},
          {"marker_jitter_m", o.jitter_m},
          {"pose_jitter",
           {{"amplitude_deg", o.pose_jitter.amplitude_deg},
            {"min_period_s", o.pose_jitter.min_period_s},
            {"max_period_s", o.pose_jitter.max_period_s},
            {"components", o.pose_jitter.components},
            {"splits", "train"}}},
          {"corruption",
           {{"occlusion_sigma", c.occlusion_sigma},
            {"shift_sigma", c.shift_sigma},
            {"clip_sigmas", c.clip_sigmas},
            {"shift_beta_m", c.shift_beta_m},
            {"gap_fraction", c.gap_fraction},
            {"gap_mean_frames", c.gap_lengths.empty() ? 0.0 : c.gap_lengths.mean()}}},
          {"visibility",
           {{"min_cameras", v.min_cameras}, {"epsilon_m", v.epsilon}, {"count_all_cameras", v.count_all_cameras}}},
          {"compress", o.compress}};
}

Json SynthSummary::to_json() const {
  auto gaps = [](const OcclusionStats& s) { return s.binned_gaps(); };
  Json j;
  j["frames"] = frames;
  j["shards"] = shards;
  j["occluded_fraction"] = final_mask.missing_fraction();
  j["mean_gap_frames"] = final_mask.mean_gap_frames();
  j["seconds"] = seconds;
  j["frames_per_second"] = frames_per_second();
  j["ray_occluded_fraction"] = ray.missing_fraction();
  j["ray_mean_gap_frames"] = ray.mean_gap_frames();
  j["random_only_occluded_fraction"] = random_only.missing_fraction();
  j["random_only_mean_gap_frames"] = random_only.mean_gap_frames();
  j["gap_buckets"] = {{"bins", {"1", "2-5", "6-10", "11-30", "31-120", ">120"}},
                      {"final", gaps(final_mask)},
                      {"ray", gaps(ray)},
                      {"random_only", gaps(random_only)}};
  auto kl_json = [](const KlResult& k) {
    return Json{{"markers", k.markers}, {"gaps", k.gaps}, {"combined", k.combined}, {"matched_markers", k.matched_markers}};
  };
  if (kl_ray || kl_final || kl_random_only) {
    Json k = Json::object();
    if (kl_ray) k["ray"] = kl_json(*kl_ray);
    if (kl_final) k["final"] = kl_json(*kl_final);
    if (kl_random_only) k["random_only"] = kl_json(*kl_random_only);
    j["kl"] = k;
  }
  Json per = Json::array();
  std::map<std::string, OcclusionStats> takes;
  for (const auto& o : outcomes) {
    per.push_back({{"index", o.index},
                   {"file", o.file},
                   {"motion", o.motion},
                   {"take", o.take},
                   {"body", o.body},
                   {"split", o.split},
                   {"frames", o.frames},
                   {"occluded_fraction", o.final_mask.missing_fraction()},
                   {"mean_gap_frames", o.final_mask.mean_gap_frames()},
                   {"ray_occluded_fraction", o.ray.missing_fraction()},
                   {"ray_mean_gap_frames", o.ray.mean_gap_frames()},
                   {"root_scale", o.root_scale},
                   {"ground_shift_m", o.ground_shift}});
    merge(takes[o.take], o.ray);
  }
  j["per_shard"] = per;
  Json pt = Json::object();
  for (const auto& [take, s] : takes) pt[take] = omc::to_json(s);
  j["per_take"] = pt;
  return j;
}

std::string SynthSummary::text() const {
  std::string s;
  s += fmt::format("{} shard(s), {} frames in {:.1f} s ({:.0f} frames/s)\n", shards, frames, seconds,
                   frames_per_second());
  auto line = [&](const char* label, const OcclusionStats& st) {
    auto b = st.binned_gaps();
    s += fmt::format("  {:<12} occluded {:.4f}, {} gaps, mean gap {:.2f} frames (1:{} 2-5:{} 6-10:{} 11-30:{} "
                     "31-120:{} >120:{})\n",
                     label, st.missing_fraction(), st.gap_count(), st.mean_gap_frames(), b[0], b[1], b[2], b[3], b[4],
                     b[5]);
  };
  line("rays", ray);
  line("final", final_mask);
  line("random-only", random_only);
  auto kl = [&](const char* label, const std::optional<KlResult>& k) {
    if (k)
      s += fmt::format("  KL({}||ref) markers {:.4f}, gaps {:.4f}, combined {:.4f} ({} markers matched)\n", label,
                       k->markers, k->gaps, k->combined, k->matched_markers);
  };
  kl("rays", kl_ray);
  kl("final", kl_final);
  kl("random-only", kl_random_only);
  return s;
}

SynthSummary run_synth(const SynthOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  auto warn = o.warn ? o.warn : [](const std::string& w) { std::fprintf(stderr, "warning: %s\n", w.c_str()); };
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    throw Error(fmt::format("synth: --shard {}/{} is not a valid i/N (0 <= i < N)", o.shard_index, o.shard_count));
  if (o.out.empty()) throw Error("synth: no output folder (--out)");
  if (o.max_frames < 0) throw Error("synth: --max-frames must be >= 0");
  const auto files = collect_motion_files(o.motions);
  const MarkerLayout layout = MarkerLayout::builtin(o.layout);
  const CameraRig rig = CameraRig::preset(o.rig);
  std::string rig_name = rig.name().empty() ? fs::path(o.rig).stem().string() : rig.name();
  const auto rig_warnings = rig.validate();
  for (const auto& w : rig_warnings) warn("rig: " + w);

  const DatasetPlan plan = plan_dataset(files, o.shapes, o.seed, layout.name(), rig_name, o.shard_count, o.splits);
  Json settings = synth_settings_json(o);
  settings["layout_name"] = layout.name();
  settings["rig_name"] = rig_name;
  settings["rig_cameras"] = rig.size();
  fs::create_directories(o.out);
  Json manifest = manifest_json(plan, settings);
  manifest["processes"] = o.shard_count;
  save_json(o.out / "manifest.json", manifest);

  // This process's shards, grouped by motion (one task reads a motion once).
  std::vector<int> mine;
  for (const auto& s : plan.shards)
    if (s.process == o.shard_index) mine.push_back(s.index);
  std::map<int, std::vector<int>> by_motion;  // motion -> positions in `mine`
  for (size_t i = 0; i < mine.size(); ++i) by_motion[plan.shards[mine[i]].motion].push_back(static_cast<int>(i));
  std::vector<std::pair<int, std::vector<int>>> groups(by_motion.begin(), by_motion.end());

  // Bodies this process needs: built once, markers attached once per body.
  std::vector<int> need;
  for (int i : mine) need.push_back(plan.shards[i].body);
  std::sort(need.begin(), need.end());
  need.erase(std::unique(need.begin(), need.end()), need.end());
  BodyOptions bo;
  bo.makehuman_dir = o.assets;
  auto model = make_body(o.body, bo);
  std::vector<BuiltBody> bodies(plan.bodies.size());
  parallel_for_blocks(static_cast<std::int64_t>(need.size()), 1, [&](std::int64_t b0, std::int64_t b1) {
    for (std::int64_t k = b0; k < b1; ++k) {
      const auto& pb = plan.bodies[need[k]];
      auto& out = bodies[need[k]];
      out.instance = model->build(pb.shape);
      MarkerAttachmentOptions mo;
      mo.jitter_m = o.jitter_m;
      mo.seed = stable_hash(pb.id, o.seed);
      out.markers = attach_markers(*out.instance, layout, mo);
    }
  });
  if (!need.empty())
    for (const auto& w : rig.validate(bodies[need.front()].instance.get()))
      if (std::find(rig_warnings.begin(), rig_warnings.end(), w) == rig_warnings.end())
        warn("rig with body " + plan.bodies[need.front()].id + ": " + w);

  SynthSummary summary;
  summary.outcomes.resize(mine.size());
  ProgressOptions po;
  po.label = "synth";
  po.unit = "shards";
  po.force = false;
  std::optional<ProgressBar> bar;
  if (o.progress) bar.emplace(static_cast<std::int64_t>(mine.size()), po);
  tbb::enumerable_thread_specific<Worker> workers;
  const auto marker_names = layout.names();
  const Json body_kind = to_string(o.body);

  parallel_for_blocks(static_cast<std::int64_t>(groups.size()), 1, [&](std::int64_t g0, std::int64_t g1) {
    Worker& w = workers.local();
    if (!w.raycaster) w.raycaster = make_raycaster(o.raycaster);
    for (std::int64_t g = g0; g < g1; ++g) {
      const auto& pm = plan.motions[groups[g].first];
      int first_frame = 0;
      const MotionFile mf = read_capture_motion(pm.file, o.max_frames, &first_frame);
      for (int pos : groups[g].second) {
        const PlannedShard& ps = plan.shards[mine[pos]];
        const PlannedBody& pb = plan.bodies[ps.body];
        const BodyInstance& body = *bodies[ps.body].instance;
        const auto& markers = bodies[ps.body].markers;
        RetargetSummary rs;
        Motion rm = retarget_onto_body(mf, body, &rs);
        const bool jittered = o.pose_jitter.amplitude_deg > 0 && ps.split == "train";
        if (jittered) {
          PoseJitterOptions pj = o.pose_jitter;
          pj.seed = stable_hash("pose/" + ps.file, o.seed);
          rm = jitter_pose(rm, pj);
        }
        const int F = rm.frames, K = static_cast<int>(markers.size()), J = body.joint_count();
        Shard s;
        s.allocate(F, K, J);
        std::vector<std::uint8_t> vis(size_t(F) * K, 0);
        std::vector<Eigen::Vector3f> clean(size_t(F) * K);
        for (int f = 0; f < F; ++f) {
          forward_kinematics(body.skeleton, rm, f, w.pose);
          compute_skinning_matrices(body, w.pose, w.ws);
          skin_markers(markers, w.ws, w.marker_pos);
          track_body_mesh(*w.raycaster, body, w.ws, f == 0);
          const size_t row = size_t(f) * K;
          compute_visibility(rig, *w.raycaster, w.marker_pos.data(), K, o.visibility, &vis[row], &s.cameras[row]);
          for (int k = 0; k < K; ++k) clean[row + k] = w.marker_pos[k].cast<float>();
          for (int j = 0; j < J; ++j) {
            const size_t fj = size_t(f) * J + j;
            const Vec3& p = w.pose.positions[j];
            const Mat3 R = w.pose.rotations[j].toRotationMatrix();
            for (int a = 0; a < 3; ++a) {
              s.J_t[fj * 3 + a] = float(p[a]);
              for (int b = 0; b < 3; ++b) s.J_R[fj * 9 + a * 3 + b] = float(R(a, b));
            }
            const Quat& q = rm.rotation(f, j);
            s.J_local[fj * 4 + 0] = float(q.w());
            s.J_local[fj * 4 + 1] = float(q.x());
            s.J_local[fj * 4 + 2] = float(q.y());
            s.J_local[fj * 4 + 3] = float(q.z());
          }
          for (int a = 0; a < 3; ++a) s.root_t[size_t(f) * 3 + a] = float(rm.root_positions[f][a]);
        }
        CorruptionOptions co = o.corruption;
        co.seed = stable_hash(ps.file, o.seed);
        const CorruptionResult cr = corrupt_markers(F, K, clean.data(), vis.data(), co);
        const CorruptionResult rnd = corrupt_markers(F, K, clean.data(), nullptr, co);
        for (size_t i = 0; i < size_t(F) * K; ++i) {
          for (int a = 0; a < 3; ++a) {
            s.M[i * 3 + a] = clean[i][a];
            s.M1[i * 3 + a] = cr.positions[i][a];
          }
          s.visible[i] = cr.visible[i];
          s.shifted[i] = cr.shifted[i];
          s.ray_occluded[i] = vis[i] ? 0 : 1;
        }
        for (int j = 0; j < J; ++j) {
          s.parents[j] = body.skeleton.parent(j);
          s.joint_names[j] = body.skeleton.name(j);
          for (int a = 0; a < 3; ++a) s.rest_joints[size_t(j) * 3 + a] = float(body.rest_joints[j][a]);
        }
        for (int k = 0; k < K; ++k) {
          s.marker_names[k] = markers[k].name;
          for (int a = 0; a < 3; ++a) s.rest_markers[size_t(k) * 3 + a] = float(markers[k].rest_position[a]);
        }
        s.fps = float(rm.fps);
        s.body_shape = body.shape.vector();
        s.meta = {{"motion_file", pm.file.string()},
                  {"motion", pm.id},
                  {"take", pm.take},
                  {"format", mf.format},
                  {"first_frame", first_frame},
                  {"frames", F},
                  {"body", {{"kind", body_kind}, {"id", pb.id}, {"split", pb.split}, {"shape", body_shape_to_json(pb.shape)}}},
                  {"layout", layout.name()},
                  {"rig", rig_name},
                  {"raycaster", to_string(o.raycaster)},
                  {"split", ps.split},
                  {"seed", o.seed},
                  {"corruption_seed", co.seed},
                  {"pose_jitter_deg", jittered ? o.pose_jitter.amplitude_deg : 0.0},
                  {"retarget", {{"root_scale", rs.root_scale}, {"ground_shift_m", rs.ground_shift}}},
                  {"generator", settings}};
        write_shard(o.out / ps.file, s, o.compress);

        ShardOutcome& out = summary.outcomes[pos];
        out.index = ps.index;
        out.file = ps.file;
        out.motion = pm.id;
        out.take = pm.take;
        out.body = pb.id;
        out.split = ps.split;
        out.frames = F;
        out.ray = compute_stats(marker_names, F, vis.data());
        out.final_mask = compute_stats(marker_names, F, cr.visible.data());
        out.random_only = compute_stats(marker_names, F, rnd.visible.data());
        for (auto* st : {&out.ray, &out.final_mask, &out.random_only}) st->sources = {ps.file};
        out.root_scale = rs.root_scale;
        out.ground_shift = rs.ground_shift;
        if (bar) bar->advance();
      }
    }
  });
  if (bar) bar->finish();

  summary.shards = static_cast<int>(mine.size());
  for (const auto& out : summary.outcomes) {
    summary.frames += out.frames;
    merge(summary.ray, out.ray);
    merge(summary.final_mask, out.final_mask);
    merge(summary.random_only, out.random_only);
  }
  if (o.reference && summary.frames > 0) {
    try {
      summary.kl_ray = kl_divergence(summary.ray, *o.reference);
      summary.kl_final = kl_divergence(summary.final_mask, *o.reference);
      summary.kl_random_only = kl_divergence(summary.random_only, *o.reference);
    } catch (const Error& e) {
      warn(std::string("KL against the reference: ") + e.what());
    }
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Json part = summary.to_json();
  part["process"] = o.shard_index;
  part["processes"] = o.shard_count;
  save_json(o.out / fmt::format("summary-{}-of-{}.json", o.shard_index, o.shard_count), part);
  return summary;
}

}  // namespace omc
