#include "openmocap/train/refine_calibration.hpp"

#include <fmt/format.h>

#include <cmath>
#include <memory>

#include "openmocap/core/error.hpp"
#include "openmocap/core/progress.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/solver/metrics.hpp"
#include "openmocap/train/evaluation.hpp"

namespace omc {

namespace {

struct Item {
  const ShardReader* reader;
  int index;
};

std::vector<int> spaced_frames(int frames, int max_frames) {
  std::vector<int> f;
  const int n = max_frames > 0 ? std::min(max_frames, frames) : frames;
  for (int i = 0; i < n; ++i) f.push_back(static_cast<int>(static_cast<std::int64_t>(i) * frames / n));
  return f;
}

}  // namespace

RefineCalibration calibrate_segment_refine(const SolverModel& model, const std::vector<std::filesystem::path>& data,
                                           const RefineCalibrationOptions& o) {
  const SolverConfig& c = model.config();
  const int J = c.num_joints();
  const std::vector<Vec3> rest = card_rest_joints(model.card());
  if (o.prior_weights.empty()) throw Error("refine-calibrate: no candidate prior weight");
  for (double w : o.prior_weights)
    if (!std::isfinite(w) || w < 0) throw Error(fmt::format("refine-calibrate: prior weight {} is not >= 0", w));

  std::vector<std::unique_ptr<ShardReader>> readers;
  std::vector<Item> items;
  for (const auto& d : data) {
    readers.push_back(std::make_unique<ShardReader>(d));
    for (int i : readers.back()->split(o.split))
      if (readers.back()->exists(i)) items.push_back({readers.back().get(), i});
  }
  if (items.empty()) throw Error("refine-calibrate: no shard of split '" + o.split + "' in the given data folders");

  // Pass 1: the joints whose local rotation never leaves the identity.
  std::vector<double> max_local_deg(static_cast<size_t>(J), 0.0);
  ProgressOptions po;
  po.label = "refine-calibrate";
  po.unit = "shards";
  std::unique_ptr<ProgressBar> bar;
  if (o.progress) bar = std::make_unique<ProgressBar>(static_cast<std::int64_t>(2 * items.size()), po);
  for (const auto& it : items) {
    const std::string name = (it.reader->dir() / it.reader->entries()[it.index].file).string();
    Shard s = it.reader->load(it.index);
    check_shard_matches_model(s, c, name);
    for (int f = 0; f < s.frames; ++f)
      for (int j = 0; j < J; ++j) {
        const double w = std::min(1.0, std::abs(static_cast<double>(s.J_local[(static_cast<size_t>(f) * J + j) * 4])));
        max_local_deg[j] = std::max(max_local_deg[j], 2.0 * std::acos(w) * 180.0 / M_PI);
      }
    if (bar) bar->advance();
  }
  SegmentRefineConfig all;
  for (int j = 0; j < J; ++j)
    if (c.parents[j] >= 0 && max_local_deg[j] <= o.fixed_tolerance_deg) all.fixed_joints.push_back(c.joint_names[j]);
  const SegmentRefiner refiner(c, rest, all);  // segments only: no joint refined yet

  // Pass 2: error sums per joint (with its followers), network and each weight.
  const size_t nw = o.prior_weights.size();
  std::vector<double> net_sum(static_cast<size_t>(J), 0.0), net_joint(static_cast<size_t>(J), 0.0);
  // ref_each[j][w]: j's own error sum when its owner is refined with weight w.
  std::vector<std::vector<double>> ref_each(static_cast<size_t>(J), std::vector<double>(nw, 0.0));
  std::int64_t frames = 0;
  SolverModel::Workspace ws;
  SolveOptions so;
  so.segment_refine = false;
  so.mirror_rotation = o.mirror_rotation;
  std::vector<SolverModel::Output> out;
  std::vector<Vec3f> m;
  std::vector<std::uint8_t> vis;
  std::vector<Vec3> jg, mg;
  std::vector<Mat3> rg;
  std::vector<double> net_err(static_cast<size_t>(J));
  for (const auto& it : items) {
    Shard s = it.reader->load(it.index);
    const std::vector<int> fr = spaced_frames(s.frames, o.max_frames_per_shard);
    const int n = static_cast<int>(fr.size());
    shard_solver_input(s, fr.data(), n, m, vis);
    model.solve_batch(m.data(), vis.data(), n, out, ws, so);
    for (int i = 0; i < n; ++i) {
      const auto& r = out[i];
      if (!r.valid) continue;
      shard_frame_truth(s, fr[i], jg, rg, mg);
      ++frames;
      for (int j = 0; j < J; ++j) net_err[j] = rotation_error_deg(r.joint_rotations[j].toRotationMatrix(), rg[j]);
      for (int j = 0; j < J; ++j) {
        net_joint[j] += net_err[j];
        if (!refiner.has_segment(j)) continue;
        const auto& fol = refiner.followers(j);
        double net = net_err[j];
        for (int f : fol) net += net_err[f];
        net_sum[j] += net;
        for (size_t w = 0; w < nw; ++w) {
          const Mat3 R = refiner.refine_joint(j, o.prior_weights[w], r.joints, r.markers, r.joint_rotations[j])
                             .toRotationMatrix();
          ref_each[j][w] += rotation_error_deg(R, rg[j]);
          for (int f : fol) ref_each[f][w] += rotation_error_deg(R, rg[f]);
        }
      }
    }
    if (bar) bar->advance();
  }
  if (bar) bar->finish();
  if (frames == 0) throw Error("refine-calibrate: no frame of split '" + o.split + "' could be solved");

  // Per joint: the best weight, kept only when it gains enough.
  RefineCalibration result;
  result.config.fixed_joints = all.fixed_joints;
  const auto non_leaf = non_leaf_joints(c.parents);
  std::vector<double> final_joint = net_joint;  // per-joint sums after the choice
  Json joints = Json::array();
  for (int j = 0; j < J; ++j) {
    if (!refiner.has_segment(j)) continue;
    const auto& fol = refiner.followers(j);
    const double count = static_cast<double>(frames) * static_cast<double>(1 + fol.size());
    std::vector<double> total(nw);
    for (size_t w = 0; w < nw; ++w) {
      total[w] = ref_each[j][w];
      for (int f : fol) total[w] += ref_each[f][w];
    }
    Json weights = Json::array();
    size_t best = 0;
    for (size_t w = 0; w < nw; ++w) {
      weights.push_back(Json{{"prior_weight", o.prior_weights[w]}, {"deg", total[w] / count}});
      if (total[w] < total[best]) best = w;
    }
    const double net = net_sum[j] / count, refined = total[best] / count;
    const bool chosen = net - refined >= o.min_gain_deg;
    Json e{{"joint", c.joint_names[j]}, {"network_deg", net}, {"weights", weights},
           {"refined_deg", chosen ? refined : net}, {"chosen", chosen ? Json(o.prior_weights[best]) : Json()}};
    Json fn = Json::array();
    for (int f : fol) fn.push_back(c.joint_names[f]);
    e["followers"] = fn;
    joints.push_back(e);
    if (chosen) {
      result.config.prior_weights[c.joint_names[j]] = o.prior_weights[best];
      final_joint[j] = ref_each[j][best];
      for (int f : fol) final_joint[f] = ref_each[f][best];
    }
  }
  double joe_net = 0.0, joe_ref = 0.0;
  int nl = 0;
  for (int j = 0; j < J; ++j)
    if (non_leaf[j]) {
      joe_net += net_joint[j];
      joe_ref += final_joint[j];
      ++nl;
    }
  Json fixed = result.config.fixed_joints;
  result.report = Json{{"split", o.split},
                       {"shards", static_cast<int>(items.size())},
                       {"frames", frames},
                       {"fixed_joints", fixed},
                       {"fixed_tolerance_deg", o.fixed_tolerance_deg},
                       {"mirror_rotation", model.mirrors_rotation(so)},
                       {"joe_network_deg", joe_net / (static_cast<double>(frames) * nl)},
                       {"joe_refined_deg", joe_ref / (static_cast<double>(frames) * nl)},
                       {"joints", joints},
                       {"segment_refine", result.config.to_json()}};
  return result;
}

std::string refine_calibration_text(const Json& r) {
  std::string s = fmt::format("refine-calibrate: split {}, {} shards, {} frames; fixed joints:", r.value("split", ""),
                              r.value("shards", 0), r.value("frames", 0));
  for (const auto& f : r["fixed_joints"]) s += " " + f.get<std::string>();
  s += "\n";
  s += fmt::format("  {:<18} {:>10} {:>10} {:>8}\n", "joint", "network", "refined", "weight");
  for (const auto& j : r["joints"])
    s += fmt::format("  {:<18} {:>10.2f} {:>10.2f} {:>8}\n", j["joint"].get<std::string>(),
                     j["network_deg"].get<double>(), j["refined_deg"].get<double>(),
                     j["chosen"].is_null() ? std::string("-") : fmt::format("{:g}", j["chosen"].get<double>()));
  s += fmt::format("  JOE (non-leaf joints): network {:.2f} deg, with the refinement {:.2f} deg{}\n",
                   r["joe_network_deg"].get<double>(), r["joe_refined_deg"].get<double>(),
                   r.value("mirror_rotation", false) ? " (rotations averaged with the mirror image's)" : "");
  return s;
}

}  // namespace omc
