// openmocap train: the one training loop of every architecture (data in
// memory, occlusion-weighted batches with augmentation: rotation about Z,
// translation, mirroring; AdamW with warm-up + cosine decay; validation
// every epoch; CSV log; model export) and the solver's own strategy
// (stages, checkpoints with resume, Eigen validation). The learned
// baselines plug their networks in through train::ArchStrategy
// (baseline_training.cpp).
#include "openmocap/train/trainer.hpp"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <memory>
#include <random>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json_number.hpp"
#include "openmocap/core/progress.hpp"
#include "openmocap/dataset/sampler.hpp"
#include "openmocap/dataset/shard.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/solver/alignment.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/train/baseline_nets.hpp"
#include "openmocap/train/baseline_training.hpp"
#include "openmocap/train/cpu_runtime.hpp"
#include "openmocap/train/evaluation.hpp"
#include "openmocap/train/nets.hpp"
#include "training_loop.hpp"

namespace omc {

namespace fs = std::filesystem;

bool training_available() { return true; }

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop = true; }

/// The arrays of one shard the trainer needs (train split, in memory).
struct TrainShard {
  int F = 0;
  std::vector<float> M1, M, Jt, JR;
  std::vector<std::uint8_t> vis, shifted;
};

struct ValSet {
  std::vector<Shard> shards;
  std::vector<std::vector<int>> frames;  ///< per shard, the fixed subset
  std::int64_t total = 0;
};

const char* kCsvHeader =
    "step,epoch,lr,samples,seconds,loss,loss_m_occ,loss_m_shift,loss_m_vis,loss_j,loss_rot,"
    "val_jpe_cm,val_joe_deg,val_marker_occ_cm,val_marker_vis_cm,frames_per_second\n";

std::string csv_num(double v) { return std::isfinite(v) ? fmt::format("{:.5g}", v) : std::string(""); }

/// lr multiplier: linear warm-up then cosine from 1 to min_ratio over progress p in [0, 1].
double lr_factor(std::int64_t step, double p, int warmup, double min_ratio) {
  const double w = warmup > 0 ? std::min(1.0, static_cast<double>(step + 1) / warmup) : 1.0;
  p = std::clamp(p, 0.0, 1.0);
  return w * (min_ratio + (1.0 - min_ratio) * 0.5 * (1.0 + std::cos(M_PI * p)));
}

void atomic_torch_save(const std::function<void(torch::serialize::OutputArchive&)>& save, const fs::path& path) {
  const fs::path tmp = path.string() + ".tmp";
  torch::serialize::OutputArchive a;
  save(a);
  a.save_to(tmp.string());
  fs::rename(tmp, path);
}

const char* kCkptPosition = "checkpoint_position.pt";
const char* kCkptRotation = "checkpoint_rotation.pt";

/// The solver (PositionNet -> Kabsch -> RotationNet) with its stages:
/// "position" and "rotation" train one net (the other frozen), "both" one
/// pass through both with the rotation net fed the detached, aligned
/// position outputs.
class SolverStrategy : public train::ArchStrategy {
 public:
  SolverStrategy(const TrainOptions& o, const train::DataSummary& d, const Json* state, const fs::path& state_path)
      : o_(o) {
    if (state) {
      config_ = SolverConfig::from_json(state->at("architecture"), state_path.string());
    } else if (!o.init.empty()) {
      config_ = read_model_files(o.init).card.config;
      if (o.fresh_rotation) {
        config_.rot_depth = o.rot_depth;
        config_.use_joint_tokens = o.use_joint_tokens;
        config_.rotation_relative = false;
        config_.marker_anchors.clear();
        train::set_rotation_inputs(config_, o, MarkerLayout::builtin(config_.layout));
      } else if (o.rotation_relative && !config_.rotation_relative) {
        throw Error("train: --rot-relative with --init needs --fresh-rotation (the init's rotation net reads positions only)");
      } else if (o.rotation_joint_markers && !config_.rotation_joint_markers) {
        throw Error("train: --rot-joint-markers with --init needs --fresh-rotation (the init's rotation net does not "
                    "read its joints' markers)");
      }
    } else {
      config_ = train::fresh_config(o, d);
    }
    if (o.grow_blocks < 0) throw Error("train: --grow-blocks must be >= 0");
    if (o.grow_blocks > 0 && !state) {  // on resume the checkpoint's architecture is already grown
      if (o.init.empty()) throw Error("train: --grow-blocks needs --init MODEL_DIR");
      if (o.fresh_rotation) throw Error("train: --grow-blocks and --fresh-rotation do not go together");
      if (o.stage != "rotation") config_.depth += o.grow_blocks;
      if (o.stage != "position") config_.rot_depth += o.grow_blocks;
    }
    if (!state && o.keep_visible_m >= 0) config_.keep_visible_m = o.keep_visible_m;
    config_.validate();
    if (o.stage == "rotation" && !state && o.init.empty())
      throw Error("train: --stage rotation needs a trained position net: --init MODEL_DIR or --resume");
    if (o.fresh_rotation && (o.init.empty() || o.stage == "position"))
      throw Error("train: --fresh-rotation needs --init MODEL_DIR and stage rotation or both");
    torch::manual_seed(o.seed);
    if (o.init.empty() || state) {
      nets_ = train::make_nets(config_);
    } else if (o.grow_blocks > 0) {
      nets_ = train::load_grown_model(o.init, config_);
    } else if (o.fresh_rotation) {
      nets_ = train::make_nets(config_);
      const std::string npz = model_weights_path(o.init).string();
      train::load_module_weights(read_model_files(o.init).weights, "position.", *nets_.position, npz);
    } else {
      nets_ = train::load_model(o.init);
      nets_.config = config_;  // the init's architecture, with this run's keep_visible_m
    }
    if (state) {
      torch::serialize::InputArchive a;
      a.load_from((o.out / kCkptPosition).string());
      nets_.position->load(a);
      torch::serialize::InputArchive b;
      b.load_from((o.out / kCkptRotation).string());
      nets_.rotation->load(b);
    }
    train::set_block_dropout(nets_.rotation->blocks, o.rot_dropout);
    train_pos_ = o.stage != "rotation";
    train_rot_ = o.stage != "position";
    for (auto& p : nets_.position->parameters()) p.set_requires_grad(train_pos_);
  }
  const SolverConfig& config() const override { return config_; }
  std::vector<torch::nn::Module*> trainable() override {
    std::vector<torch::nn::Module*> m;
    if (train_pos_) m.push_back(nets_.position.ptr().get());
    if (train_rot_) m.push_back(nets_.rotation.ptr().get());
    return m;
  }
  void set_train(bool on) override {
    nets_.train(on);
    if (!train_pos_) nets_.position->eval();
  }
  train::StepLoss step(const train::StepBatch& b) override {
    train::PositionNetImpl::Output pos;
    train::StepLoss l;
    l.total = torch::zeros({});
    {
      std::unique_ptr<torch::NoGradGuard> ng;
      if (!train_pos_) ng = std::make_unique<torch::NoGradGuard>();
      pos = nets_.position->forward(b.markers, b.visible);
      if (train_pos_) {
        auto dm = (pos.markers - b.gt_markers).norm(2, -1) * 100.0;  // cm
        auto mean_w = [&](const torch::Tensor& w) { return (dm * w).sum() / w.sum().clamp_min(1.0); };
        auto l_occ = mean_w(b.w_occ), l_sh = mean_w(b.w_shift), l_cl = mean_w(b.w_clean);
        auto l_j = (pos.joints - b.gt_joints).norm(2, -1).mean() * 100.0;
        l.total = l.total + l_occ + l_sh + 2.0 * l_j + o_.w_vis * l_cl;
        l.m_occ = l_occ.item<double>();
        l.m_shift = l_sh.item<double>();
        l.m_clean = l_cl.item<double>();
        l.joints = l_j.item<double>();
      }
    }
    if (train_rot_) {
      auto pm = train::keep_visible(pos.markers.detach(), b.markers, b.visible, config_.keep_visible_m);
      auto pj = pos.joints.detach();
      auto al = train::align_batch(pm, config_);
      auto six = nets_.rotation->forward(train::apply_alignment(al, pm), train::apply_alignment(al, pj));
      auto lr_deg = train::rotation_loss(six, train::rotations_to_aligned(al, b.gt_rotations)) * (180.0 / M_PI);
      l.total = l.total + o_.w_rot * lr_deg;
      l.rot_deg = lr_deg.item<double>();
    }
    return l;
  }
  BatchSolver validation_solver(const ModelCard& card) override {
    ModelCard c = card;
    c.config = nets_.config;
    auto model = std::make_shared<SolverModel>(SolverModel::from_weights(c, train::export_weights(nets_)));
    auto ws = std::make_shared<SolverModel::Workspace>();
    return [model, ws](const Vec3f* m, const std::uint8_t* v, int n, std::vector<SolverModel::Output>& out) {
      model->solve_batch(m, v, n, out, *ws);
    };
  }
  void save_model(const fs::path& dir, const ModelCard& card) const override { train::save_model(dir, nets_, card); }
  Json card_extra() const override {
    return Json{{"arch", "openmocap"},
                {"stage", o_.stage},
                {"loss", Json{{"position", "L_Mocc + L_Mshift + 2 L_J + w_vis L_Mvis (cm)"},
                              {"w_vis", o_.w_vis},
                              {"rotation", "mean geodesic angle (deg) of the Gram-Schmidt 6D output"},
                              {"w_rot", o_.w_rot}}}};
  }
  std::string label() const override { return "stage " + o_.stage; }
  bool resumable() const override { return true; }
  void save_checkpoint(const fs::path& out) const override {
    atomic_torch_save([&](torch::serialize::OutputArchive& a) { nets_.position->save(a); }, out / kCkptPosition);
    atomic_torch_save([&](torch::serialize::OutputArchive& a) { nets_.rotation->save(a); }, out / kCkptRotation);
  }
  std::vector<torch::Tensor> all_parameters() const override { return nets_.parameters(); }

 private:
  const TrainOptions& o_;
  SolverConfig config_;
  train::SolverNets nets_;
  bool train_pos_ = true, train_rot_ = true;
};

}  // namespace

namespace train {

void set_rotation_inputs(SolverConfig& config, const TrainOptions& o, const MarkerLayout& layout) {
  if (o.rotation_relative || o.rotation_joint_markers) config.set_relative_rotation_inputs(layout);
  config.rotation_joint_markers = o.rotation_joint_markers;
}

SolverConfig fresh_config(const TrainOptions& o, const DataSummary& d) {
  SolverConfig config;
  config.width = o.width;
  config.depth = o.depth;
  config.heads = o.heads;
  config.rot_depth = o.rot_depth;
  config.mlp_ratio = o.mlp_ratio;
  config.use_joint_tokens = o.use_joint_tokens;
  MarkerLayout layout = MarkerLayout::builtin(d.layout_name);
  if (layout.names() != d.marker_names)
    throw Error("train: the shards' marker names are not those of layout " + d.layout_name);
  config.set_layout(layout, d.mean_rest_markers);
  config.joint_names = d.joint_names;
  config.parents = d.parents;
  set_rotation_inputs(config, o, layout);
  return config;
}

}  // namespace train

std::string TrainSummary::text() const {
  return fmt::format(
      "trained {} steps ({} samples) in {:.1f} min total, {:.0f} frames/s this session{}\n"
      "  val: JPE {} cm, JOE {} deg, marker occluded {} cm, visible {} cm (best JPE {} cm)\n"
      "  model: {}\n",
      steps, samples, seconds / 60.0, frames_per_second, stopped_by_budget ? " (stopped by time budget)" : "",
      // val / best_val need not be objects (contains() is false then): a missing metric prints n/a.
      format_json_number(val.contains("jpe_cm") ? val["jpe_cm"] : Json()),
      format_json_number(val.contains("joe_deg") ? val["joe_deg"] : Json()),
      format_json_number(val.contains("marker_occluded_cm") ? val["marker_occluded_cm"] : Json()),
      format_json_number(val.contains("marker_visible_cm") ? val["marker_visible_cm"] : Json()),
      format_json_number(best_val.contains("jpe_cm") ? best_val["jpe_cm"] : Json()), model_dir.string());
}

TrainSummary run_training(const TrainOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto t_start = clock::now();
  train::check_arch(o.arch, "train");
  const bool solver = o.arch == "openmocap";
  if (!solver && (o.grow_blocks != 0 || o.rot_dropout != 0))
    throw Error("train: --grow-blocks and --rot-dropout are for --arch openmocap (the solver), not " + o.arch);
  if (o.data.empty()) throw Error("train: no --data folder");
  if (o.out.empty()) throw Error("train: no --out folder");
  if (solver && o.stage != "position" && o.stage != "rotation" && o.stage != "both")
    throw Error("train: --stage must be position, rotation or both, not '" + o.stage + "'");
  if (!solver) train::check_baseline_options(o);
  if (o.epochs <= 0 && o.time_budget_min <= 0) throw Error("train: give --epochs or --time-budget (or both)");
  if (o.batch <= 0 || o.epoch_steps <= 0) throw Error("train: --batch and --epoch-steps must be positive");
  const train::CpuRuntime runtime = train::configure_cpu_runtime({.threads = o.threads});
  fs::create_directories(o.out);
  const fs::path ckpt_opt = o.out / "checkpoint_optimizer.pt", state_path = o.out / "state.json",
                 csv_path = o.out / "log.csv", model_dir = o.out / "model", best_dir = o.out / "best";
  auto say = [&](const std::string& s) {
    std::fputs(s.c_str(), stderr);
    std::fflush(stderr);
  };

  // ---- data -----------------------------------------------------------------
  std::vector<std::unique_ptr<ShardReader>> readers;
  train::DataSummary ds;
  Json data_card = Json::object();
  Json folders = Json::array();
  std::vector<TrainShard> train;
  OcclusionSampler sampler(OcclusionSamplerOptions{o.occlusion_alpha, 1.0});
  std::vector<Vec3> rest_marker_sum, rest_joint_sum;
  int rest_count = 0;
  std::int64_t train_frames = 0;
  ValSet val;
  int missing_shards = 0;
  auto check_names = [&](const Shard& s, const std::string& name) {
    if (ds.marker_names.empty()) {
      ds.marker_names = s.marker_names;
      ds.joint_names = s.joint_names;
      ds.parents.assign(s.parents.begin(), s.parents.end());
      return;
    }
    if (s.marker_names != ds.marker_names)
      throw Error::in_file(name, "marker names differ from the first shard's (one layout per training run)");
    if (s.joint_names != ds.joint_names || std::vector<int>(s.parents.begin(), s.parents.end()) != ds.parents)
      throw Error::in_file(name, "skeleton (joint names or parents) differs from the first shard's");
  };
  auto transform = [&](Shard& s, const std::string& name) {
    if (!o.shard_transform) return;
    o.shard_transform(s, name);
    s.check(name);
  };
  if (!o.data_weights.empty() && o.data_weights.size() != o.data.size())
    throw Error(fmt::format("train: {} --data-weight values for {} --data folders (give one per folder, or none)",
                            o.data_weights.size(), o.data.size()));
  for (size_t i = 0; i < o.data_weights.size(); ++i)
    if (!(o.data_weights[i] > 0) || !std::isfinite(o.data_weights[i]))
      throw Error(fmt::format("train: --data-weight {} (for {}) must be a finite number > 0", o.data_weights[i],
                              o.data[i].string()));
  for (size_t di = 0; di < o.data.size(); ++di) {
    const fs::path& d = o.data[di];
    const double folder_weight = o.data_weights.empty() ? 1.0 : o.data_weights[di];
    readers.push_back(std::make_unique<ShardReader>(d));
    const auto& r = *readers.back();
    const Json settings = r.manifest().value("settings", Json::object());
    const std::string lay = settings.value("layout_name", settings.value("layout", std::string("cmu41")));
    if (ds.layout_name.empty()) ds.layout_name = settings.value("layout", lay);
    int n_train = 0, n_val = 0;
    std::int64_t f_train = 0;
    for (int i : r.split("train")) {
      if (!r.exists(i)) {
        ++missing_shards;
        continue;
      }
      const std::string name = (r.dir() / r.entries()[i].file).string();
      Shard s = r.load(i);
      check_names(s, name);
      if (s.frames == 0) continue;
      // Rest pose of this body, centred on its markers' per-axis median.
      std::vector<Vec3> rm(s.markers), rj(s.joints);
      for (int k = 0; k < s.markers; ++k) rm[k] = Vec3(s.rest_markers[3 * k], s.rest_markers[3 * k + 1], s.rest_markers[3 * k + 2]);
      for (int j = 0; j < s.joints; ++j) rj[j] = Vec3(s.rest_joints[3 * j], s.rest_joints[3 * j + 1], s.rest_joints[3 * j + 2]);
      const Vec3 c = median_centre(rm);
      if (rest_marker_sum.empty()) {
        rest_marker_sum.assign(s.markers, Vec3::Zero());
        rest_joint_sum.assign(s.joints, Vec3::Zero());
      }
      for (int k = 0; k < s.markers; ++k) rest_marker_sum[k] += rm[k] - c;
      for (int j = 0; j < s.joints; ++j) rest_joint_sum[j] += rj[j] - c;
      ++rest_count;
      if (o.max_train_frames > 0 && train_frames + s.frames > o.max_train_frames) continue;
      sampler.add(s, folder_weight);
      transform(s, name);
      TrainShard t;
      t.F = s.frames;
      t.M1 = std::move(s.M1);
      t.M = std::move(s.M);
      t.Jt = std::move(s.J_t);
      t.JR = std::move(s.J_R);
      t.vis = std::move(s.visible);
      t.shifted = std::move(s.shifted);
      train.push_back(std::move(t));
      train_frames += s.frames;
      f_train += s.frames;
      ++n_train;
    }
    for (int i : r.split("val")) {
      if (!r.exists(i)) continue;
      const std::string name = (r.dir() / r.entries()[i].file).string();
      Shard s = r.load(i);
      check_names(s, name);
      if (s.frames == 0) continue;
      transform(s, name);
      val.total += s.frames;
      val.shards.push_back(std::move(s));
      ++n_val;
    }
    folders.push_back(Json{{"folder", fs::absolute(d).lexically_normal().string()},
                           {"train_shards", n_train},
                           {"train_frames", f_train},
                           {"val_shards", n_val},
                           {"sampling_weight", folder_weight},
                           {"body", settings.value("body", std::string())},
                           {"layout", lay},
                           {"rig", settings.value("rig_name", settings.value("rig", std::string()))},
                           {"shapes_per_split", settings.value("shapes_per_split", 0)},
                           {"max_frames", settings.value("max_frames", 0)},
                           {"corruption", settings.value("corruption", Json::object())},
                           // synth --pose-jitter (train shards only); {} for data made before it.
                           {"pose_jitter", settings.value("pose_jitter", Json::object())}});
  }
  if (train.empty()) throw Error("train: no train-split shard found in the --data folders");
  const int K = static_cast<int>(ds.marker_names.size()), J = static_cast<int>(ds.joint_names.size());
  ds.mean_rest_markers.resize(K);
  for (int k = 0; k < K; ++k) ds.mean_rest_markers[k] = rest_marker_sum[k] / rest_count;

  // Fixed validation subset: evenly spaced frames, spread over the val shards.
  if (!val.shards.empty()) {
    const std::int64_t want = o.val_frames > 0 ? std::min<std::int64_t>(o.val_frames, val.total) : val.total;
    for (const auto& s : val.shards) {
      std::vector<int> f;
      const std::int64_t n = std::max<std::int64_t>(1, (want * s.frames + val.total - 1) / val.total);
      for (std::int64_t i = 0; i < n && i < s.frames; ++i) f.push_back(static_cast<int>(i * s.frames / n));
      val.frames.push_back(std::move(f));
    }
  }
  std::int64_t val_used = 0;
  for (const auto& f : val.frames) val_used += static_cast<std::int64_t>(f.size());

  // ---- networks (the architecture's strategy) -----------------------------------
  Json state = Json::object();
  const bool resuming = solver && o.resume && fs::exists(state_path) && fs::exists(o.out / kCkptPosition);
  if (o.resume && !resuming) say(fmt::format("train: nothing to resume in {} (starting fresh)\n", o.out.string()));
  if (resuming) state = load_json(state_path);
  std::unique_ptr<train::ArchStrategy> arch =
      solver ? std::make_unique<SolverStrategy>(o, ds, resuming ? &state : nullptr, state_path)
             : train::make_baseline_strategy(o, ds);
  const SolverConfig& config = arch->config();
  if (config.marker_names != ds.marker_names || config.joint_names != ds.joint_names)
    throw Error("train: the data's markers or joints differ from the model being trained/resumed");
  // Mean rest joints of the training bodies (the BVH skeleton of `solve`).
  Json rest_joints = Json::array();
  const Json init_card = o.init.empty() ? Json::object() : load_json(model_card_path(o.init));
  Json init_extra = init_card.value("extra", Json::object());
  // Where the weights came from (the card's own training_time_s counts this
  // run only): the init model's command, time and steps, and its own init.
  Json lineage = Json();
  if (resuming && state.contains("init")) {
    lineage = state["init"];
  } else if (!o.init.empty()) {
    lineage = Json{{"model", o.init.string()},
                   {"command", init_card.value("command", std::string())},
                   {"training_time_s", init_card.value("training_time_s", 0.0)},
                   {"steps", init_extra.value("steps", 0)},
                   {"stage", init_extra.value("stage", std::string())},
                   {"fresh_rotation", o.fresh_rotation}};
    if (o.grow_blocks > 0) lineage["grown_blocks"] = o.grow_blocks;
    if (init_extra.contains("init")) lineage["init"] = init_extra["init"];
    // A merged init (scripts/merge-nets.py) got its position net from another run: keep that record.
    if (init_extra.contains("merged")) lineage["merged"] = init_extra["merged"];
  }
  if (resuming && state.contains("rest_joints")) {
    rest_joints = state["rest_joints"];
  } else if (init_extra.is_object() && init_extra.contains("rest_joints")) {
    rest_joints = init_extra["rest_joints"];
  } else {
    for (int j = 0; j < J; ++j) {
      Vec3 p = rest_joint_sum[j] / rest_count;
      rest_joints.push_back({p.x(), p.y(), p.z()});
    }
  }

  std::vector<torch::Tensor> decay, no_decay;
  for (torch::nn::Module* m : arch->trainable())
    for (auto& p : m->named_parameters(true)) {
      const bool is_matrix = p.value().dim() == 2 && p.key().find("weight") != std::string::npos;
      (is_matrix ? decay : no_decay).push_back(p.value());
    }
  std::vector<torch::Tensor> trainable = decay;
  trainable.insert(trainable.end(), no_decay.begin(), no_decay.end());
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(decay, std::make_unique<torch::optim::AdamWOptions>(
                                 torch::optim::AdamWOptions(o.lr).weight_decay(o.weight_decay)));
  groups.emplace_back(no_decay,
                      std::make_unique<torch::optim::AdamWOptions>(torch::optim::AdamWOptions(o.lr).weight_decay(0.0)));
  torch::optim::AdamW opt(groups, torch::optim::AdamWOptions(o.lr));
  std::int64_t step = 0, samples = 0;
  double prior_seconds = 0;
  int epoch = 0;
  Json best_val = Json::object(), last_val = Json::object();
  double schedule_seconds = o.time_budget_min * 60.0;
  std::int64_t total_steps = o.epochs > 0 ? static_cast<std::int64_t>(o.epochs) * o.epoch_steps : 0;
  if (resuming) {
    if (state.value("stage", std::string()) == o.stage && fs::exists(ckpt_opt)) {
      torch::serialize::InputArchive a;
      a.load_from(ckpt_opt.string());
      opt.load(a);
    } else {
      say("train: stage changed (or no optimizer state): fresh optimizer moments\n");
    }
    step = state.value("step", std::int64_t(0));
    samples = state.value("samples", std::int64_t(0));
    prior_seconds = state.value("seconds", 0.0);
    epoch = state.value("epoch", 0);
    best_val = state.value("best_val", Json::object());
    last_val = state.value("val", Json::object());
    if (state.value("stage", std::string()) != o.stage) {
      // A new stage restarts its own schedule.
      step = 0;
      prior_seconds = 0;
      best_val = Json::object();
    }
    // The schedule's horizon extends by this session's budget.
    schedule_seconds = prior_seconds + o.time_budget_min * 60.0;
    if (total_steps > 0) total_steps += step;
  }

  // Mirror maps (left/right) of markers and joints.
  std::vector<int> mirror_k(K), mirror_j(J);
  bool can_mirror = o.mirror;
  {
    MarkerLayout layout = MarkerLayout::builtin(config.layout.empty() ? ds.layout_name : config.layout);
    for (int k = 0; k < K; ++k) {
      const int m = layout.mirror_index(k);
      mirror_k[k] = m;
      if (m < 0 || m >= K) can_mirror = false;
    }
    for (int j = 0; j < J; ++j) {
      auto it = std::find(ds.joint_names.begin(), ds.joint_names.end(), mirror_joint_name(ds.joint_names[j]));
      if (it == ds.joint_names.end()) {
        can_mirror = false;
        mirror_j[j] = j;
      } else {
        mirror_j[j] = static_cast<int>(it - ds.joint_names.begin());
      }
    }
    if (o.mirror && !can_mirror) say("train: layout or skeleton has no complete left/right map: no mirroring\n");
  }

  // ---- card, logging ------------------------------------------------------------
  data_card["folders"] = folders;
  data_card["train_shards"] = static_cast<int>(train.size());
  data_card["train_frames"] = train_frames;
  data_card["val_shards"] = static_cast<int>(val.shards.size());
  data_card["val_frames_per_epoch"] = val_used;
  data_card["missing_train_shards"] = missing_shards;
  data_card["sampling"] = Json{{"rule", "OcclusionSampler w = folder sampling_weight * (1 + alpha * o)"},
                               {"alpha", o.occlusion_alpha}};
  data_card["augmentation"] = Json{{"rotate_z", o.augment},
                                   {"translate_xy_m", o.augment ? o.translate_m : 0.0},
                                   {"mirror_p", can_mirror ? 0.5 : 0.0}};
  if (!o.shard_transform_info.is_null()) data_card["shard_transform"] = o.shard_transform_info;
  const bool new_csv = !(resuming && fs::exists(csv_path));
  std::ofstream csv(csv_path, new_csv ? std::ios::trunc : std::ios::app);
  if (!csv) throw Error::in_file(csv_path.string(), "cannot write the training log");
  if (new_csv) csv << kCsvHeader;
  std::int64_t parameters = 0;
  for (const auto& p : arch->all_parameters()) parameters += p.numel();
  say(fmt::format("train: {}, {} parameters, {} train shards ({} frames), {} val shards ({} frames per "
                  "validation), K {} J {}, width {} depth {} rot_depth {} heads {}{}; data loaded in {:.1f} s\n",
                  arch->label(), parameters, train.size(), train_frames, val.shards.size(), val_used, K, J,
                  config.width, config.depth, config.rot_depth, config.heads,
                  resuming ? fmt::format(", resumed at step {}", step) : std::string(),
                  std::chrono::duration<double>(clock::now() - t_start).count()));
  say("train: " + train::describe(runtime) + "\n");

  auto make_card = [&](double seconds) {
    ModelCard card;
    card.data = data_card;
    card.command = o.command;
    card.training_time_s = seconds;
    card.metrics = Json{{"val", last_val}, {"best_val", best_val}};
    card.extra = arch->card_extra();
    card.extra.update(Json{{"steps", step},
                           {"samples", samples},
                           {"epochs", epoch},
                           {"epoch_steps", o.epoch_steps},
                           {"batch", o.batch},
                           {"parameters", parameters},
                           {"optimizer", Json{{"name", "AdamW"},
                                              {"lr", o.lr},
                                              {"weight_decay", o.weight_decay},
                                              {"warmup_steps", o.warmup_steps},
                                              {"schedule", total_steps > 0 ? "cosine over steps" : "cosine over time budget"},
                                              {"min_lr_ratio", o.min_lr_ratio},
                                              {"grad_clip", o.grad_clip}}},
                           {"seed", o.seed},
                           {"torch_threads", torch::get_num_threads()},
                           {"rest_joints", rest_joints}});
    if (!o.shard_transform_info.is_null()) card.extra["shard_transform"] = o.shard_transform_info;
    if (!lineage.is_null()) card.extra["init"] = lineage;
    if (o.rot_dropout > 0) card.extra["rot_dropout"] = o.rot_dropout;
    return card;
  };

  // ---- batch buffers ------------------------------------------------------------
  const int B = o.batch;
  std::vector<float> in_m(static_cast<size_t>(B) * K * 3), gt_m(in_m.size()), gt_j(static_cast<size_t>(B) * J * 3),
      gt_r(static_cast<size_t>(B) * J * 9), w_occ(static_cast<size_t>(B) * K), w_shift(w_occ.size()),
      w_clean(w_occ.size()), vis_f(w_occ.size());
  std::vector<std::uint8_t> vis_u(w_occ.size());
  std::vector<double> scratch(K);
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(step) + 1);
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
        const double a = 2.0 * M_PI * uni(rng);
        R = Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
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

  // ---- validation ------------------------------------------------------------------
  auto validate = [&]() -> Json {
    if (val.shards.empty()) return Json::object();
    torch::NoGradGuard ng;
    arch->set_train(false);
    const BatchSolver solve = arch->validation_solver(make_card(0));
    MetricsAccumulator acc(config.parents);
    std::int64_t skipped = 0;
    for (size_t i = 0; i < val.shards.size(); ++i)
      evaluate_shard_frames(solve, val.shards[i], val.frames[i], acc, nullptr, &skipped, 256);
    arch->set_train(true);
    Json j = acc.result().to_json();
    j["skipped_frames"] = skipped;
    return j;
  };

  // ---- loop --------------------------------------------------------------------------
  g_stop = false;
  auto old_int = std::signal(SIGINT, on_stop_signal);
  auto old_term = std::signal(SIGTERM, on_stop_signal);
  const double budget_s = o.time_budget_min > 0 ? o.time_budget_min * 60.0 : 0.0;
  ProgressOptions po;
  po.label = "train " + (solver ? o.stage : o.arch);
  po.unit = total_steps > 0 ? "steps" : "s";
  po.force = false;
  std::unique_ptr<ProgressBar> bar;
  std::int64_t bar_total = total_steps > 0 ? total_steps - step : static_cast<std::int64_t>(budget_s);
  if (o.progress) bar = std::make_unique<ProgressBar>(bar_total, po);
  std::int64_t session_samples = 0;
  double session_train_s = 0;
  bool stopped_by_budget = false;
  auto session_elapsed = [&] { return std::chrono::duration<double>(clock::now() - t_start).count(); };
  double bar_s = 0;
  arch->set_train(true);

  while (true) {
    if (total_steps > 0 && step >= total_steps) break;
    if (budget_s > 0 && session_elapsed() >= budget_s) {
      stopped_by_budget = true;
      break;
    }
    if (g_stop) break;
    double sums[6] = {0, 0, 0, 0, 0, 0};
    int n_steps = 0;
    double lr_now = o.lr;
    const auto t_epoch = clock::now();
    for (int i = 0; i < o.epoch_steps; ++i) {
      if (total_steps > 0 && step >= total_steps) break;
      if (budget_s > 0 && session_elapsed() >= budget_s) break;
      if (g_stop) break;
      const double train_s = prior_seconds + session_train_s +
                             std::chrono::duration<double>(clock::now() - t_epoch).count();
      const double p = total_steps > 0 ? static_cast<double>(step) / total_steps
                                       : (schedule_seconds > 0 ? train_s / schedule_seconds : 0.0);
      lr_now = o.lr * lr_factor(step, p, o.warmup_steps, o.min_lr_ratio);
      for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr_now);

      fill_batch();
      train::StepBatch batch;
      batch.markers = torch::from_blob(in_m.data(), {B, K, 3}, torch::kFloat);
      batch.visible = torch::from_blob(vis_f.data(), {B, K}, torch::kFloat);
      batch.gt_markers = torch::from_blob(gt_m.data(), {B, K, 3}, torch::kFloat);
      batch.gt_joints = torch::from_blob(gt_j.data(), {B, J, 3}, torch::kFloat);
      batch.gt_rotations = torch::from_blob(gt_r.data(), {B, J, 3, 3}, torch::kFloat);
      batch.w_occ = torch::from_blob(w_occ.data(), {B, K}, torch::kFloat);
      batch.w_shift = torch::from_blob(w_shift.data(), {B, K}, torch::kFloat);
      batch.w_clean = torch::from_blob(w_clean.data(), {B, K}, torch::kFloat);
      const train::StepLoss l = arch->step(batch);
      const double parts[6] = {l.total.item<double>(), l.m_occ, l.m_shift, l.m_clean, l.joints, l.rot_deg};
      opt.zero_grad();
      l.total.backward();
      if (o.grad_clip > 0) torch::nn::utils::clip_grad_norm_(trainable, o.grad_clip);
      opt.step();
      for (int k = 0; k < 6; ++k) sums[k] += parts[k];
      ++n_steps;
      ++step;
      samples += B;
      session_samples += B;
      if (bar) {
        if (total_steps > 0) {
          bar->advance(1);
        } else {
          const double e = session_elapsed();
          const auto whole = static_cast<std::int64_t>(e) - static_cast<std::int64_t>(bar_s);
          if (whole > 0) {
            bar->advance(whole);
            bar_s += static_cast<double>(whole);
          }
        }
      }
    }
    if (n_steps == 0) break;
    session_train_s += std::chrono::duration<double>(clock::now() - t_epoch).count();
    ++epoch;
    last_val = validate();
    last_val["step"] = step;
    last_val["train_loss"] = sums[0] / n_steps;
    const bool improved =
        !last_val.contains("jpe_cm") || !last_val["jpe_cm"].is_number() ? false
        : (!best_val.contains("jpe_cm") || !best_val["jpe_cm"].is_number() ||
           last_val["jpe_cm"].get<double>() < best_val["jpe_cm"].get<double>());
    if (improved) best_val = last_val;
    const double seconds = prior_seconds + session_train_s;
    const double fps = session_train_s > 0 ? session_samples / session_train_s : 0.0;
    csv << step << ',' << epoch << ',' << csv_num(lr_now) << ',' << samples << ',' << csv_num(seconds);
    for (int k = 0; k < 6; ++k) csv << ',' << csv_num(sums[k] / n_steps);
    csv << ',' << csv_num(json_number_or_nan(last_val, "jpe_cm")) << ','
        << csv_num(json_number_or_nan(last_val, "joe_deg")) << ','
        << csv_num(json_number_or_nan(last_val, "marker_occluded_cm")) << ','
        << csv_num(json_number_or_nan(last_val, "marker_visible_cm")) << ',' << csv_num(fps) << '\n';
    csv.flush();
    say(fmt::format("{}epoch {} step {} lr {:.2e} loss {:.3f} (m_occ {:.2f} m_shift {:.2f} m_vis {:.2f} j {:.2f} "
                    "rot {:.2f}) val JPE {} JOE {} occ {} | {:.1f} min, {:.0f} frames/s\n",
                    bar ? "\n" : "", epoch, step, lr_now, sums[0] / n_steps, sums[1] / n_steps, sums[2] / n_steps,
                    sums[3] / n_steps, sums[4] / n_steps, sums[5] / n_steps,
                    csv_num(json_number_or_nan(last_val, "jpe_cm")), csv_num(json_number_or_nan(last_val, "joe_deg")),
                    csv_num(json_number_or_nan(last_val, "marker_occluded_cm")), seconds / 60.0, fps));
    if (arch->resumable()) {
      // Checkpoint (atomic files) and state.
      arch->save_checkpoint(o.out);
      atomic_torch_save([&](torch::serialize::OutputArchive& a) { opt.save(a); }, ckpt_opt);
      state = Json{{"format", "openmocap-train-state"},
                   {"stage", o.stage},
                   {"step", step},
                   {"samples", samples},
                   {"seconds", seconds},
                   {"epoch", epoch},
                   {"val", last_val},
                   {"best_val", best_val},
                   {"architecture", config.to_json()},
                   {"rest_joints", rest_joints},
                   {"command", o.command}};
      if (!lineage.is_null()) state["init"] = lineage;
      save_json(state_path, state);
    }
    arch->save_model(model_dir, make_card(seconds));
    if (improved) arch->save_model(best_dir, make_card(seconds));
  }
  if (bar) bar->finish();
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);

  TrainSummary sum;
  sum.steps = step;
  sum.samples = samples;
  sum.seconds = prior_seconds + session_train_s;
  sum.frames_per_second = session_train_s > 0 ? session_samples / session_train_s : 0.0;
  sum.val = last_val;
  sum.best_val = best_val;
  sum.model_dir = model_dir;
  sum.stopped_by_budget = stopped_by_budget;
  if (!fs::exists(model_weights_path(model_dir))) arch->save_model(model_dir, make_card(sum.seconds));
  return sum;
}

}  // namespace omc
