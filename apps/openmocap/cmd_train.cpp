// openmocap train: the solver networks from dataset shards (train/trainer.hpp).
#include <fmt/format.h>

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <iterator>

#include "commands.hpp"
#include "torch_missing.hpp"
#include "openmocap/core/error.hpp"
#if OPENMOCAP_HAVE_TORCH
#include "openmocap/baselines/neighbour_fill_net.hpp"
#include "openmocap/train/trainer.hpp"
#endif

namespace omc::cli {

namespace {
/// This process's arguments (Linux /proc/self/cmdline; empty where there is none).
std::vector<std::string> process_args() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> args;
  std::string cur;
  for (char c : std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>())) {
    if (c == '\0') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  return args;
}

/// This process's command line, for the model card.
std::string command_line() {
  const std::vector<std::string> args = process_args();
  std::string out;
  for (size_t i = 0; i < args.size(); ++i) out += (i ? " " : "") + args[i];
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out.empty() ? std::string("openmocap train") : out;
}

/// libtorch's OpenMP threads spin while they wait; on the shared 2-core
/// machines that more than halves training speed (34 -> 95 frames/s
/// measured). OMP_WAIT_POLICY is read when the OpenMP runtime loads, so when
/// it is unset the process re-executes itself once with PASSIVE.
void ensure_passive_openmp() {
  if (std::getenv("OMP_WAIT_POLICY")) return;
  std::vector<std::string> args = process_args();
  if (args.empty()) return;
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  ::setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
  ::execv("/proc/self/exe", argv.data());  // returns only on failure: go on as we are
}
}  // namespace

Runner register_train(CLI::App& app) {
  auto* sub = app.add_subcommand("train", "Train the solver (position net, alignment, rotation net) on synth shards");
#if OPENMOCAP_HAVE_TORCH
  static TrainOptions o;
  static std::vector<std::string> data;
  static std::string out, init;
  sub->add_option("--data", data, "Dataset folders (openmocap synth; manifest.json each)")->required()->expected(1, -1);
  sub->add_option("--data-weight", o.data_weights,
                  "Sampling weight of each --data folder, in their order (multiplies its frames' occlusion "
                  "weights; default 1 each)")
      ->expected(1, -1);
  sub->add_option("--out", out, "Folder for checkpoints, state.json, log.csv and the exported model/")->required();
  sub->add_option("--stage", o.stage, "position, rotation or both (one pass trains both nets)")
      ->check(CLI::IsMember({"position", "rotation", "both"}));
  sub->add_flag("--resume", o.resume, "Continue from the checkpoint in --out");
  sub->add_option("--init", init, "Start from the weights of a model folder (architecture from its card)");
  sub->add_flag("--fresh-rotation", o.fresh_rotation,
                "With --init: load only the position net; a new rotation net of --rot-depth blocks");
  sub->add_option("--grow-blocks", o.grow_blocks,
                  "With --init: append this many attention blocks to each net the stage trains, each "
                  "starting as the identity (a deeper model that begins where the init ends)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--rot-dropout", o.rot_dropout,
                  "Residual dropout in the rotation net's blocks while training (0: off; pass it again on --resume)")
      ->check(CLI::Range(0.0, 0.95));
  sub->add_option("--arch", o.arch,
                  "openmocap (the solver), denoiser (Holden 2018 MLP), no-chain or coupled (ablations), "
                  "neighbour-fill (the denoiser MLP on markers completed by the neighbour fill); "
                  "see docs/RESULTS.md \"Learned baselines and ablations\"")
      ->check(CLI::IsMember({"openmocap", "denoiser", "no-chain", "coupled", "neighbour-fill"}));
  static std::string fill_subject = "gt";
  static NeighbourFillNetOptions fill;
  sub->add_option("--fill-subject", fill_subject,
                  "neighbour-fill: segment rest offsets per shard from its ground truth (gt: J_t/J_R/M of the "
                  "first --fill-calib-frames frames) or its rest pose (rest)")
      ->check(CLI::IsMember({"gt", "rest"}));
  sub->add_option("--fill-calib-frames", fill.calibration_frames, "neighbour-fill: frames of the gt calibration (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--fill-gap", fill.fill.max_gap_frames, "neighbour-fill: longest interpolated gap, frames")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--dense-width", o.dense_width, "denoiser: width of the residual dense blocks")
      ->check(CLI::PositiveNumber);
  sub->add_option("--dense-blocks", o.dense_blocks, "denoiser: residual dense blocks")->check(CLI::NonNegativeNumber);
  sub->add_flag("--layer-norm", o.dense_layer_norm, "denoiser: LayerNorm before each block's Linear");
  sub->add_option("--head-hidden", o.head_hidden, "no-chain: hidden width of the joint MLP head")
      ->check(CLI::PositiveNumber);
  sub->add_option("--width", o.width, "Token width")->check(CLI::PositiveNumber);
  sub->add_option("--depth", o.depth, "Attention blocks of the position net")->check(CLI::NonNegativeNumber);
  sub->add_option("--rot-depth", o.rot_depth, "Attention blocks of the rotation net")->check(CLI::NonNegativeNumber);
  sub->add_flag("--rot-relative", o.rotation_relative,
                "Rotation net tokens also read each marker's vector from its segment's joint and each "
                "joint's vectors to its parent and children (with --init: needs --fresh-rotation)");
  sub->add_flag("--rot-joint-markers", o.rotation_joint_markers,
                "Also --rot-relative, and each rotation-net joint token reads the vectors to the markers "
                "anchored on it (the pelvis: its waist markers; with --init: needs --fresh-rotation)");
  static double keep_visible_mm = -1.0;
  sub->add_option("--keep-visible-mm", keep_visible_mm,
                  "Solver: a visible marker the position net moves by less than this is output as observed, and "
                  "the rotation net reads it so (default: 0 = off for a fresh model, the init's with --init)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--heads", o.heads, "Attention heads")->check(CLI::PositiveNumber);
  sub->add_option("--mlp-ratio", o.mlp_ratio, "Block MLP width / token width")->check(CLI::PositiveNumber);
  sub->add_option("--batch", o.batch, "Frames per step")->check(CLI::PositiveNumber);
  sub->add_option("--epoch-steps", o.epoch_steps, "Steps per epoch (validation, log row, checkpoint)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--epochs", o.epochs, "Epochs (0: until --time-budget)")->check(CLI::NonNegativeNumber);
  sub->add_option("--time-budget", o.time_budget_min, "Minutes of wall time for the whole command (loading included); stop gracefully, validate, save")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--lr", o.lr, "Peak learning rate (AdamW)")->check(CLI::PositiveNumber);
  sub->add_option("--weight-decay", o.weight_decay, "AdamW weight decay (matrices only)");
  sub->add_option("--warmup", o.warmup_steps, "Linear warm-up steps")->check(CLI::NonNegativeNumber);
  sub->add_option("--min-lr-ratio", o.min_lr_ratio, "Final lr / peak lr of the cosine decay");
  sub->add_option("--grad-clip", o.grad_clip, "Max global gradient norm (0: off)");
  sub->add_option("--w-vis", o.w_vis, "Weight of the clean visible marker term of L_P");
  sub->add_option("--w-rot", o.w_rot, "Weight of the rotation loss (deg) in stage both");
  sub->add_option("--seed", o.seed, "Seed of initialisation, sampling and augmentation");
  sub->add_option("--threads", o.threads, "Threads of libtorch and OpenBLAS (0: their defaults)")->check(CLI::NonNegativeNumber);
  sub->add_option("--occlusion-alpha", o.occlusion_alpha, "Sampler weight 1 + alpha * occluded fraction (0: uniform)");
  sub->add_flag("!--no-augment", o.augment, "No random rotation about Z / translation");
  sub->add_flag("!--no-mirror", o.mirror, "No mirrored samples");
  sub->add_option("--val-frames", o.val_frames, "Frames of the val split per validation (0: all)");
  sub->add_option("--max-train-frames", o.max_train_frames, "Cap on loaded train frames (0: all)");
  sub->add_flag("!--no-progress", o.progress, "No progress bar");
  return [] {
    o.keep_visible_m = keep_visible_mm < 0 ? -1.0 : keep_visible_mm / 1000.0;
    for (const auto& d : data) o.data.emplace_back(d);
    o.out = out;
    o.init = init;
    ensure_passive_openmp();
    o.command = command_line();
    if (o.arch == "neighbour-fill") {
      fill.subject = subject_source_from_name(fill_subject);
      set_neighbour_fill_transform(o, fill);
    }
    const TrainSummary s = run_training(o);
    std::cout << s.text();
    return 0;
  };
#else
  return torch_missing_runner("train", "train");
#endif
}

}  // namespace omc::cli
