// Training loop of the learned baselines (train/baseline_training.hpp). The
// data, sampling and augmentation follow src/train/trainer.cpp line by line
// so that every architecture sees the same frames; what differs is the
// network and the single joint loss.
#include "openmocap/train/baseline_training.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/dataset/sampler.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/solver/alignment.hpp"
#include "openmocap/train/baseline_nets.hpp"

namespace omc {

namespace fs = std::filesystem;

namespace {

struct TrainShard {
  int F = 0;
  std::vector<float> M1, M, Jt, JR;
  std::vector<std::uint8_t> vis, shifted;
};

double lr_factor(std::int64_t step, double p, int warmup, double min_ratio) {
  const double w = warmup > 0 ? std::min(1.0, static_cast<double>(step + 1) / warmup) : 1.0;
  p = std::clamp(p, 0.0, 1.0);
  return w * (min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + std::cos(M_PI * p)));
}

std::string csv_num(double v) { return std::isfinite(v) ? fmt::format("{:.5g}", v) : std::string(""); }
double json_num(const Json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : std::nan("");
}

}  // namespace

TrainSummary run_baseline_training(const TrainOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto t_start = clock::now();
  train::check_arch(o.arch, "train");
  if (o.arch == "openmocap") throw Error("train: arch 'openmocap' is trained by run_training");
  if (o.data.empty()) throw Error("train: no --data folder");
  if (o.out.empty()) throw Error("train: no --out folder");
  if (o.stage != "both")
    throw Error("train: --arch " + o.arch + " trains all its outputs at once (--stage both), not '" + o.stage + "'");
  if (o.resume) throw Error("train: --resume is not supported for --arch " + o.arch + " (use --init MODEL_DIR)");
  if (o.epochs <= 0 && o.time_budget_min <= 0) throw Error("train: give --epochs or --time-budget (or both)");
  if (o.batch <= 0 || o.epoch_steps <= 0) throw Error("train: --batch and --epoch-steps must be positive");
  if (o.dense_width <= 0 || o.dense_blocks < 0 || o.head_hidden <= 0)
    throw Error("train: --dense-width and --head-hidden must be positive, --dense-blocks >= 0");
  if (o.threads > 0) torch::set_num_threads(o.threads);
  fs::create_directories(o.out);
  const fs::path csv_path = o.out / "log.csv", model_dir = o.out / "model", best_dir = o.out / "best";
  auto say = [&](const std::string& s) {
    std::fputs(s.c_str(), stderr);
    std::fflush(stderr);
  };

  // ---- data (as run_training) ----
  std::vector<std::unique_ptr<ShardReader>> readers;
  std::vector<std::string> marker_names, joint_names;
  std::vector<int> parents;
  std::string layout_name;
  Json folders = Json::array();
  std::vector<TrainShard> train;
  OcclusionSampler sampler(OcclusionSamplerOptions{o.occlusion_alpha, 1.0});
  std::vector<Vec3> rest_marker_sum;
  int rest_count = 0;
  std::int64_t train_frames = 0, val_total = 0;
  std::vector<Shard> val_shards;
  auto check_names = [&](const Shard& s, const std::string& name) {
    if (marker_names.empty()) {
      marker_names = s.marker_names;
      joint_names = s.joint_names;
      parents.assign(s.parents.begin(), s.parents.end());
      return;
    }
    if (s.marker_names != marker_names)
      throw Error::in_file(name, "marker names differ from the first shard's (one layout per training run)");
    if (s.joint_names != joint_names || std::vector<int>(s.parents.begin(), s.parents.end()) != parents)
      throw Error::in_file(name, "skeleton (joint names or parents) differs from the first shard's");
  };
  for (const auto& d : o.data) {
    readers.push_back(std::make_unique<ShardReader>(d));
    const auto& r = *readers.back();
    const Json settings = r.manifest().value("settings", Json::object());
    const std::string lay = settings.value("layout_name", settings.value("layout", std::string("cmu41")));
    if (layout_name.empty()) layout_name = settings.value("layout", lay);
    int n_train = 0, n_val = 0;
    for (int i : r.split("train")) {
      if (!r.exists(i)) continue;
      const std::string name = (r.dir() / r.entries()[i].file).string();
      Shard s = r.load(i);
      check_names(s, name);
      if (s.frames == 0) continue;
      std::vector<Vec3> rm(s.markers);
      for (int k = 0; k < s.markers; ++k)
        rm[k] = Vec3(s.rest_markers[3 * k], s.rest_markers[3 * k + 1], s.rest_markers[3 * k + 2]);
      const Vec3 c = median_centre(rm);
      if (rest_marker_sum.empty()) rest_marker_sum.assign(s.markers, Vec3::Zero());
      for (int k = 0; k < s.markers; ++k) rest_marker_sum[k] += rm[k] - c;
      ++rest_count;
      if (o.max_train_frames > 0 && train_frames + s.frames > o.max_train_frames) continue;
      sampler.add(s);
      TrainShard t;
      t.F = s.frames;
      t.M1 = std::move(s.M1);
      t.M = std::move(s.M);
      t.Jt = std::move(s.J_t);
      t.JR = std::move(s.J_R);
      t.vis = std::move(s.visible);
      t.shifted = std::move(s.shifted);
      train.push_back(std::move(t));
      train_frames += train.back().F;
      ++n_train;
    }
    for (int i : r.split("val")) {
      if (!r.exists(i)) continue;
      const std::string name = (r.dir() / r.entries()[i].file).string();
      Shard s = r.load(i);
      check_names(s, name);
      if (s.frames == 0) continue;
      val_total += s.frames;
      val_shards.push_back(std::move(s));
      ++n_val;
    }
    folders.push_back(Json{{"folder", fs::absolute(d).lexically_normal().string()},
                           {"train_shards", n_train},
                           {"val_shards", n_val},
                           {"layout", lay},
                           {"corruption", settings.value("corruption", Json::object())}});
  }
  if (train.empty()) throw Error("train: no train-split shard found in the --data folders");
  const int K = static_cast<int>(marker_names.size()), J = static_cast<int>(joint_names.size());
  std::vector<std::vector<int>> val_frames;
  if (!val_shards.empty()) {
    const std::int64_t want = o.val_frames > 0 ? std::min<std::int64_t>(o.val_frames, val_total) : val_total;
    for (const auto& s : val_shards) {
      std::vector<int> f;
      const std::int64_t n = std::max<std::int64_t>(1, (want * s.frames + val_total - 1) / val_total);
      for (std::int64_t i = 0; i < n && i < s.frames; ++i) f.push_back(static_cast<int>(i * s.frames / n));
      val_frames.push_back(std::move(f));
    }
  }

  // ---- networks ----
  SolverConfig config;
  train::ArchOptions aopt;
  aopt.dense_width = o.dense_width;
  aopt.dense_blocks = o.dense_blocks;
  aopt.layer_norm = o.dense_layer_norm;
  aopt.head_hidden = o.head_hidden;
  torch::manual_seed(o.seed);
  train::ArchNets nets;
  if (!o.init.empty()) {
    ModelCard init_card;
    nets = train::load_arch_model(o.init, &init_card);
    if (nets.arch != o.arch)
      throw Error::in_file(model_card_path(o.init).string(),
                           "--init model is arch '" + nets.arch + "', not '" + o.arch + "'");
    config = nets.config;
  } else {
    config.width = o.width;
    config.depth = o.depth;
    config.heads = o.heads;
    config.rot_depth = o.rot_depth;
    config.mlp_ratio = o.mlp_ratio;
    config.use_joint_tokens = o.use_joint_tokens;
    MarkerLayout layout = MarkerLayout::builtin(layout_name);
    if (layout.names() != marker_names)
      throw Error("train: the shards' marker names are not those of layout " + layout_name);
    std::vector<Vec3> rest(K);
    for (int k = 0; k < K; ++k) rest[k] = rest_marker_sum[k] / rest_count;
    config.set_layout(layout, rest);
    config.joint_names = joint_names;
    config.parents = parents;
    config.validate();
    nets = train::make_arch_nets(o.arch, config, aopt);
  }
  if (config.marker_names != marker_names || config.joint_names != joint_names)
    throw Error("train: the data's markers or joints differ from the --init model's");

  std::vector<torch::Tensor> decay, no_decay;
  for (auto& [prefix, m] : nets.modules())
    for (auto& p : m->named_parameters(true)) {
      const bool is_matrix = p.value().dim() == 2 && p.key().find("weight") != std::string::npos;
      (is_matrix ? decay : no_decay).push_back(p.value());
    }
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(decay, std::make_unique<torch::optim::AdamWOptions>(
                                 torch::optim::AdamWOptions(o.lr).weight_decay(o.weight_decay)));
  groups.emplace_back(no_decay,
                      std::make_unique<torch::optim::AdamWOptions>(torch::optim::AdamWOptions(o.lr).weight_decay(0.0)));
  torch::optim::AdamW opt(groups, torch::optim::AdamWOptions(o.lr));
  std::int64_t parameters = 0;
  for (auto& p : nets.parameters()) parameters += p.numel();

  // Mirror maps (left/right).
  std::vector<int> mirror_k(K), mirror_j(J);
  bool can_mirror = o.mirror;
  {
    MarkerLayout layout = MarkerLayout::builtin(config.layout.empty() ? layout_name : config.layout);
    for (int k = 0; k < K; ++k) {
      mirror_k[k] = layout.mirror_index(k);
      if (mirror_k[k] < 0 || mirror_k[k] >= K) can_mirror = false;
    }
    for (int j = 0; j < J; ++j) {
      auto it = std::find(joint_names.begin(), joint_names.end(), mirror_joint_name(joint_names[j]));
      if (it == joint_names.end()) {
        can_mirror = false;
        mirror_j[j] = j;
      } else {
        mirror_j[j] = static_cast<int>(it - joint_names.begin());
      }
    }
  }

  std::int64_t step = 0, samples = 0;
  int epoch = 0;
  Json best_val = Json::object(), last_val = Json::object();
  const std::int64_t total_steps = o.epochs > 0 ? static_cast<std::int64_t>(o.epochs) * o.epoch_steps : 0;
  const double budget_s = o.time_budget_min > 0 ? o.time_budget_min * 60.0 : 0.0;
  Json data_card = Json{{"folders", folders},
                        {"train_shards", static_cast<int>(train.size())},
                        {"train_frames", train_frames},
                        {"val_shards", static_cast<int>(val_shards.size())},
                        {"sampling", Json{{"rule", "OcclusionSampler w = 1 + alpha * o"}, {"alpha", o.occlusion_alpha}}},
                        {"augmentation", Json{{"rotate_z", o.augment},
                                              {"translate_xy_m", o.augment ? o.translate_m : 0.0},
                                              {"mirror_p", can_mirror ? 0.5 : 0.0}}}};
  auto make_card = [&](double seconds) {
    ModelCard card;
    card.data = data_card;
    card.command = o.command;
    card.training_time_s = seconds;
    card.metrics = Json{{"val", last_val}, {"best_val", best_val}};
    card.extra = Json{{"stage", "both"},
                      {"steps", step},
                      {"samples", samples},
                      {"epochs", epoch},
                      {"batch", o.batch},
                      {"parameters", parameters},
                      {"optimizer", Json{{"name", "AdamW"},
                                         {"lr", o.lr},
                                         {"weight_decay", o.weight_decay},
                                         {"warmup_steps", o.warmup_steps},
                                         {"min_lr_ratio", o.min_lr_ratio},
                                         {"grad_clip", o.grad_clip}}},
                      {"loss", Json{{"position", "L_Mocc + L_Mshift + 2 L_J + w_vis L_Mvis (cm)"},
                                    {"w_vis", o.w_vis},
                                    {"rotation", "mean geodesic angle (deg) of the world rotations"},
                                    {"w_rot", o.w_rot}}},
                      {"seed", o.seed}};
    return card;
  };
  std::ofstream csv(csv_path, std::ios::trunc);
  if (!csv) throw Error::in_file(csv_path.string(), "cannot write the training log");
  csv << "step,epoch,lr,samples,seconds,loss,loss_m_occ,loss_m_shift,loss_m_vis,loss_j,loss_rot,"
         "val_jpe_cm,val_joe_deg,val_marker_occ_cm,val_marker_vis_cm,frames_per_second\n";
  say(fmt::format("train: arch {}, {} parameters, {} train shards ({} frames), {} val shards; data loaded in {:.1f} s\n",
                  o.arch, parameters, train.size(), train_frames, val_shards.size(),
                  std::chrono::duration<double>(clock::now() - t_start).count()));

  // ---- batches (as run_training's fill_batch) ----
  const int B = o.batch;
  std::vector<float> in_m(static_cast<size_t>(B) * K * 3), gt_m(in_m.size()), gt_j(static_cast<size_t>(B) * J * 3),
      gt_r(static_cast<size_t>(B) * J * 9), w_occ(static_cast<size_t>(B) * K), w_shift(w_occ.size()),
      w_clean(w_occ.size()), vis_f(w_occ.size());
  std::vector<std::uint8_t> vis_u(w_occ.size());
  std::vector<double> scratch(K);
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + 1);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto fill_batch = [&]() {
    for (int b = 0; b < B; ++b) {
      FrameRef ref;
      const TrainShard* s = nullptr;
      for (int tries = 0;; ++tries) {
        ref = sampler.sample(rng);
        s = &train[ref.shard];
        int nv = 0;
        for (int k = 0; k < K; ++k) nv += s->vis[static_cast<size_t>(ref.frame) * K + k] ? 1 : 0;
        if (nv > 0 || tries > 100) break;
      }
      const bool mir = can_mirror && uni(rng) < 0.5;
      Mat3 R = Mat3::Identity();
      Vec3 t = Vec3::Zero();
      if (o.augment) {
        R = Eigen::AngleAxisd(2.0 * M_PI * uni(rng), Vec3::UnitZ()).toRotationMatrix();
        t = Vec3((2 * uni(rng) - 1) * o.translate_m, (2 * uni(rng) - 1) * o.translate_m, 0.0);
      }
      Mat3 S = Mat3::Identity();
      if (mir) S(0, 0) = -1;
      const Mat3 RS = R * S;
      auto tr = [&](const float* p) { return Vec3(RS * Vec3(p[0], p[1], p[2]) + t); };
      const size_t f = static_cast<size_t>(ref.frame);
      Vec3f* mk = reinterpret_cast<Vec3f*>(&in_m[static_cast<size_t>(b) * K * 3]);
      for (int k = 0; k < K; ++k) {
        const int src = mir ? mirror_k[k] : k;
        const size_t q = f * K + src, d = static_cast<size_t>(b) * K + k;
        vis_u[d] = s->vis[q];
        const Vec3 pin = tr(&s->M1[q * 3]);
        mk[k] = vis_u[d] ? Vec3f(pin.cast<float>()) : Vec3f::Zero();
        const Vec3 pg = tr(&s->M[q * 3]);
        for (int a = 0; a < 3; ++a) gt_m[d * 3 + a] = static_cast<float>(pg[a]);
        const bool sh = s->shifted[q] != 0;
        w_occ[d] = vis_u[d] ? 0.f : 1.f;
        w_shift[d] = vis_u[d] && sh ? 1.f : 0.f;
        w_clean[d] = vis_u[d] && !sh ? 1.f : 0.f;
        vis_f[d] = vis_u[d] ? 1.f : 0.f;
      }
      Vec3 c;
      robust_centre(mk, &vis_u[static_cast<size_t>(b) * K], K, c, scratch.data());
      const Vec3f cf = c.cast<float>();
      for (int k = 0; k < K; ++k) {
        const size_t d = static_cast<size_t>(b) * K + k;
        if (vis_u[d]) mk[k] -= cf;
        for (int a = 0; a < 3; ++a) gt_m[d * 3 + a] -= cf[a];
      }
      for (int j = 0; j < J; ++j) {
        const int src = mir ? mirror_j[j] : j;
        const size_t q = f * J + src, d = static_cast<size_t>(b) * J + j;
        const Vec3 p = tr(&s->Jt[q * 3]) - c;
        for (int a = 0; a < 3; ++a) gt_j[d * 3 + a] = static_cast<float>(p[a]);
        Mat3 Rw;
        for (int r = 0; r < 3; ++r)
          for (int cc = 0; cc < 3; ++cc) Rw(r, cc) = s->JR[q * 9 + r * 3 + cc];
        const Mat3 Ro = RS * Rw * S;
        for (int r = 0; r < 3; ++r)
          for (int cc = 0; cc < 3; ++cc) gt_r[d * 9 + r * 3 + cc] = static_cast<float>(Ro(r, cc));
      }
    }
  };

  auto validate = [&]() -> Json {
    if (val_shards.empty()) return Json::object();
    nets.train(false);
    MetricsAccumulator acc(config.parents);
    std::int64_t skipped = 0;
    BatchSolver solver = [&](const Vec3f* m, const std::uint8_t* v, int n, std::vector<SolverModel::Output>& out) {
      train::solve_frames(nets, m, v, n, out);
    };
    for (size_t i = 0; i < val_shards.size(); ++i)
      evaluate_shard_frames(solver, val_shards[i], val_frames[i], acc, nullptr, &skipped, 256);
    nets.train(true);
    Json j = acc.result().to_json();
    j["skipped_frames"] = skipped;
    return j;
  };

  // ---- loop ----
  double train_s = 0;
  bool stopped_by_budget = false;
  auto elapsed = [&] { return std::chrono::duration<double>(clock::now() - t_start).count(); };
  nets.train(true);
  while (true) {
    if (total_steps > 0 && step >= total_steps) break;
    if (budget_s > 0 && elapsed() >= budget_s) {
      stopped_by_budget = true;
      break;
    }
    double sums[6] = {0, 0, 0, 0, 0, 0};
    int n_steps = 0;
    double lr_now = o.lr;
    const auto t_epoch = clock::now();
    for (int i = 0; i < o.epoch_steps; ++i) {
      if (total_steps > 0 && step >= total_steps) break;
      if (budget_s > 0 && elapsed() >= budget_s) break;
      const double p = total_steps > 0 ? static_cast<double>(step) / total_steps
                                       : (budget_s > 0 ? (train_s + std::chrono::duration<double>(clock::now() - t_epoch).count()) / budget_s : 0.0);
      lr_now = o.lr * lr_factor(step, p, o.warmup_steps, o.min_lr_ratio);
      for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr_now);
      fill_batch();
      auto tin = torch::from_blob(in_m.data(), {B, K, 3}, torch::kFloat);
      auto tvis = torch::from_blob(vis_f.data(), {B, K}, torch::kFloat);
      auto pred = nets.forward(tin, tvis);
      auto l = train::arch_loss(pred, torch::from_blob(gt_m.data(), {B, K, 3}, torch::kFloat),
                                torch::from_blob(gt_j.data(), {B, J, 3}, torch::kFloat),
                                torch::from_blob(gt_r.data(), {B, J, 3, 3}, torch::kFloat),
                                torch::from_blob(w_occ.data(), {B, K}, torch::kFloat),
                                torch::from_blob(w_shift.data(), {B, K}, torch::kFloat),
                                torch::from_blob(w_clean.data(), {B, K}, torch::kFloat), o.w_vis, o.w_rot);
      opt.zero_grad();
      l.total.backward();
      if (o.grad_clip > 0) torch::nn::utils::clip_grad_norm_(nets.parameters(), o.grad_clip);
      opt.step();
      const double parts[6] = {l.total.item<double>(), l.m_occ, l.m_shift, l.m_clean, l.joints, l.rot_deg};
      for (int k = 0; k < 6; ++k) sums[k] += parts[k];
      ++n_steps;
      ++step;
      samples += B;
    }
    if (n_steps == 0) break;
    train_s += std::chrono::duration<double>(clock::now() - t_epoch).count();
    ++epoch;
    last_val = validate();
    last_val["step"] = step;
    last_val["train_loss"] = sums[0] / n_steps;
    const bool improved = last_val.contains("jpe_cm") && last_val["jpe_cm"].is_number() &&
                          (!best_val.contains("jpe_cm") || last_val["jpe_cm"].get<double>() < best_val["jpe_cm"].get<double>());
    if (improved) best_val = last_val;
    const double fps = train_s > 0 ? samples / train_s : 0.0;
    csv << step << ',' << epoch << ',' << csv_num(lr_now) << ',' << samples << ',' << csv_num(train_s);
    for (int k = 0; k < 6; ++k) csv << ',' << csv_num(sums[k] / n_steps);
    csv << ',' << csv_num(json_num(last_val, "jpe_cm")) << ',' << csv_num(json_num(last_val, "joe_deg")) << ','
        << csv_num(json_num(last_val, "marker_occluded_cm")) << ',' << csv_num(json_num(last_val, "marker_visible_cm"))
        << ',' << csv_num(fps) << '\n';
    csv.flush();
    if (o.progress)
      say(fmt::format("epoch {} step {} lr {:.2e} loss {:.3f} (j {:.2f} rot {:.2f}) val JPE {} JOE {} | {:.0f} frames/s\n",
                      epoch, step, lr_now, sums[0] / n_steps, sums[4] / n_steps, sums[5] / n_steps,
                      csv_num(json_num(last_val, "jpe_cm")), csv_num(json_num(last_val, "joe_deg")), fps));
    train::save_arch_model(model_dir, nets, make_card(train_s));
    if (improved) train::save_arch_model(best_dir, nets, make_card(train_s));
  }
  TrainSummary sum;
  sum.steps = step;
  sum.samples = samples;
  sum.seconds = train_s;
  sum.frames_per_second = train_s > 0 ? samples / train_s : 0.0;
  sum.val = last_val;
  sum.best_val = best_val;
  sum.model_dir = model_dir;
  sum.stopped_by_budget = stopped_by_budget;
  if (!fs::exists(model_weights_path(model_dir))) train::save_arch_model(model_dir, nets, make_card(train_s));
  return sum;
}

Json evaluate_model_dir(const fs::path& dir, const std::vector<fs::path>& data, const EvalOptions& options) {
  const auto files_card = ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string());
  const std::string arch = train::card_arch(files_card, model_card_path(dir).string());
  Json r;
  if (arch == "openmocap") {
    const SolverModel m = SolverModel::load(dir);
    r = evaluate_datasets(m, data, options);
  } else {
    auto nets = train::load_arch_model(dir);
    BatchSolver solver = [&](const Vec3f* m, const std::uint8_t* v, int n, std::vector<SolverModel::Output>& out) {
      train::solve_frames(nets, m, v, n, out);
    };
    r = evaluate_datasets(nets.config, solver, data, options);
  }
  r["arch"] = arch;
  return r;
}

}  // namespace omc
