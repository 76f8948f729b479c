#include "openmocap/baselines/neighbour_fill_net.hpp"

#if OPENMOCAP_HAVE_TORCH
#include <chrono>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/train/baseline_training.hpp"

namespace omc {

Json NeighbourFillNetOptions::to_json() const {
  return Json{{"subject", subject_source_name(subject)},
              {"calibration_frames", calibration_frames},
              {"rigid", fill.rigid},
              {"two_marker_previous", fill.two_marker_previous},
              {"max_rigid_rms_m", fill.max_rigid_rms_m},
              {"max_gap_frames", fill.max_gap_frames},
              {"interpolation",
               fill.interpolation == NeighbourFillOptions::Interpolation::Linear ? "linear" : "cubic_hermite"},
              {"hold", fill.hold}};
}

NeighbourFillNetOptions NeighbourFillNetOptions::from_json(const Json& j) {
  NeighbourFillNetOptions o;
  if (!j.is_object()) return o;
  o.subject = subject_source_from_name(j.value("subject", std::string("gt")));
  o.calibration_frames = j.value("calibration_frames", o.calibration_frames);
  o.fill.rigid = j.value("rigid", o.fill.rigid);
  o.fill.two_marker_previous = j.value("two_marker_previous", o.fill.two_marker_previous);
  o.fill.max_rigid_rms_m = j.value("max_rigid_rms_m", o.fill.max_rigid_rms_m);
  o.fill.max_gap_frames = j.value("max_gap_frames", o.fill.max_gap_frames);
  const std::string interp = j.value("interpolation", std::string("cubic_hermite"));
  if (interp != "linear" && interp != "cubic_hermite")
    throw Error("neighbour fill: interpolation must be linear or cubic_hermite, not '" + interp + "'");
  o.fill.interpolation = interp == "linear" ? NeighbourFillOptions::Interpolation::Linear
                                            : NeighbourFillOptions::Interpolation::CubicHermite;
  o.fill.hold = j.value("hold", o.fill.hold);
  if (o.calibration_frames < 0 || o.fill.max_gap_frames < 0 || !(o.fill.max_rigid_rms_m > 0))
    throw Error("neighbour fill: calibration_frames and max_gap_frames must be >= 0, max_rigid_rms_m > 0");
  return o;
}

std::string layout_of_markers(const std::vector<std::string>& names, const std::string& where) {
  for (const auto& l : MarkerLayout::builtin_names())
    if (MarkerLayout::builtin(l).names() == names) return l;
  throw Error::in_file(where, "its markers are not those of any built-in layout (the fill needs their bones)");
}

NeighbourFillResult fill_shard(Shard& s, const NeighbourFillNetOptions& o, const std::string& name,
                               const ShardSubjectLookup& lookup) {
  if (o.subject == SubjectSource::Markers)
    throw Error("neighbour fill: subject from markers needs a template; use gt or rest for shards");
  ShardSubjectOptions so;
  so.source = o.subject;
  so.calibration.frames = o.calibration_frames;
  const auto calibrate = [&] { return shard_subject(s, layout_of_markers(s.marker_names, name), so, name); };
  const SubjectModel subject = lookup ? lookup(s, calibrate) : calibrate();
  const Take take = take_from_shard(s, name);
  std::vector<Vec3> pos(take.positions.size());
  for (size_t i = 0; i < pos.size(); ++i) pos[i] = take.positions[i].cast<double>();
  NeighbourFillResult r = neighbour_fill(subject, s.frames, pos, take.visible, o.fill);
  for (size_t i = 0; i < r.filled.size(); ++i) {
    s.visible[i] = r.filled[i];
    for (int a = 0; a < 3; ++a) s.M1[i * 3 + a] = r.filled[i] ? static_cast<float>(r.positions[i][a]) : 0.f;
  }
  return r;
}

void set_neighbour_fill_transform(TrainOptions& t, const NeighbourFillNetOptions& o) {
  t.shard_transform = [o](Shard& s, const std::string& name) { fill_shard(s, o, name); };
  t.shard_transform_info = o.to_json();
  t.shard_transform_info["what"] = "neighbour_fill (rigid-body + temporal) of M1 before the network";
}

ShardSolver neighbour_fill_net_shard_solver(train::ArchNets& nets, const NeighbourFillNetOptions& o, ShardLog* log,
                                            ShardSubjectLookup lookup) {
  return [&nets, o, log, lookup = std::move(lookup)](const Shard& s, const std::vector<int>& frames_in,
                                                    std::vector<SolverModel::Output>& out) {
    std::vector<int> frames = frames_in;
    if (frames.empty())
      for (int f = 0; f < s.frames; ++f) frames.push_back(f);
    const auto t0 = std::chrono::steady_clock::now();
    Shard filled = s;
    const std::string name = s.meta.is_object() ? s.meta.value("file", std::string("shard")) : std::string("shard");
    const NeighbourFillResult fr = fill_shard(filled, o, name, lookup);
    const int K = s.markers, n = static_cast<int>(frames.size());
    std::vector<Vec3f> m(static_cast<size_t>(n) * K);
    std::vector<std::uint8_t> v(static_cast<size_t>(n) * K);
    for (int i = 0; i < n; ++i) {
      if (frames[i] < 0 || frames[i] >= s.frames)
        throw Error::in_file(name, "frame " + std::to_string(frames[i]) + " out of range");
      for (int k = 0; k < K; ++k) {
        const size_t q = static_cast<size_t>(frames[i]) * K + k, d = static_cast<size_t>(i) * K + k;
        v[d] = filled.visible[q];
        m[d] = v[d] ? Vec3f(filled.M1[q * 3], filled.M1[q * 3 + 1], filled.M1[q * 3 + 2]) : Vec3f(NAN, NAN, NAN);
      }
    }
    train::solve_frames(nets, m.data(), v.data(), n, out);
    // Scored on the frames with an observed marker, as every method.
    for (int i = 0; i < n; ++i) {
      int seen = 0;
      for (int k = 0; k < K; ++k) seen += s.visible[static_cast<size_t>(frames[i]) * K + k] ? 1 : 0;
      out[i].num_visible = seen;
      if (seen == 0) out[i].valid = false;
    }
    if (log)
      log->shards.push_back(Json{{"method", "neighbour-fill"},
                                 {"frames", n},
                                 {"subject", subject_source_name(o.subject)},
                                 {"fill_rules", fr.counts_json()},
                                 {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}});
  };
}

NeighbourFillModel load_neighbour_fill_model(const std::filesystem::path& dir) {
  ModelCard card;
  NeighbourFillModel m;
  m.nets = train::load_arch_model(dir, &card);
  if (m.nets.arch != "neighbour-fill")
    throw Error::in_file(model_card_path(dir).string(), "not a neighbour-fill model (arch '" + m.nets.arch + "')");
  try {
    m.options = NeighbourFillNetOptions::from_json(card.extra.value("shard_transform", Json::object()));
  } catch (const Error& e) {
    throw Error::in_file(model_card_path(dir).string(), std::string("extra.shard_transform: ") + e.what());
  }
  return m;
}

Json evaluate_neighbour_fill_model(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& data,
                                   const EvalOptions& eo) {
  NeighbourFillModel m = load_neighbour_fill_model(dir);
  Json r = evaluate_datasets(m.nets.config, neighbour_fill_net_shard_solver(m.nets, m.options), data, eo);
  r["arch"] = "neighbour-fill";
  r["neighbour_fill"] = m.options.to_json();
  return r;
}

Json evaluate_any_model(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& data,
                        const EvalOptions& eo) {
  const auto card = ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string());
  if (train::card_arch(card, model_card_path(dir).string()) == "neighbour-fill") {
    if (eo.mirror_average || eo.mirror_rotation == MirrorRotation::on)
      throw Error::in_file(model_card_path(dir).string(),
                           "mirror averaging is for 'openmocap' models; this is a 'neighbour-fill' model");
    return evaluate_neighbour_fill_model(dir, data, eo);
  }
  return evaluate_model_dir(dir, data, eo);
}

}  // namespace omc
#endif
