#pragma once
// The plan of a synthetic dataset: which motions and body shapes go to
// which split, which shards exist, and which process of a --shard i/N run
// writes each. Everything here is a pure function of the inputs and the
// settings, so every process computes the same manifest.json byte for byte
// (docs/FORMATS.md "## Dataset shards and manifest").
//
// Splits, no leakage:
//  - motions are split by take (the file stem: `02_01.amc`, `cmu-daz/02_01.bvh`
//    and `cmu/02_01.bvh` are one take, so one split): the distinct takes are
//    ordered by a hash of (take, split_seed) and the first
//    round(test_fraction * n) are test, the next round(val_fraction * n) val,
//    the rest train (at least one test and one val take once n >= 3);
//  - bodies are split by construction: every split has its own pool of
//    `shapes` body shapes, drawn from disjoint random streams;
//  - a shard pairs a motion with a body of the same split only, so a shard is
//    in train iff its motion and its body are train (test = test motion x
//    test body, val likewise), and no take or body shape is in two splits.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/body/body.hpp"
#include "openmocap/core/json.hpp"

namespace omc {

inline const std::vector<std::string> kSplitNames = {"train", "val", "test"};

struct SplitOptions {
  double val_fraction = 0.1;
  double test_fraction = 0.1;
  /// Seed of the take order only (independent of the generator's --seed, so
  /// datasets generated with different seeds share their motion splits).
  std::uint64_t split_seed = 0;
};

/// FNV-1a 64 of the bytes of `text`, unmixed (stable_hash mixes it), with
/// offset basis 1469598103934665603: the published 14695981039346656037
/// without its last digit, as first written. Kept, since the seeds of every
/// dataset made so far (and of compare's test conditions) come from it.
std::uint64_t fnv1a64(const std::string& text);
/// Stable 64-bit hash of a string (FNV-1a, then splitmix64).
std::uint64_t stable_hash(const std::string& text, std::uint64_t seed = 0);

/// Split of every take (input order kept; duplicates allowed, they get the
/// same split). Throws omc::Error for fractions outside [0, 1) or summing >= 1.
std::vector<std::string> split_takes(const std::vector<std::string>& takes, const SplitOptions& options);

/// The documented shape ranges (uniform, per parameter): gender [0, 1],
/// age [0.375, 0.75] (19 to 57 years), muscle [0.2, 0.8], weight [0.2, 0.8],
/// height [0.1, 0.9] (MakeHuman ~1.5 to ~1.9 m), proportions [0.3, 1],
/// cupsize [0.2, 0.8], firmness [0.2, 0.8], african/asian/caucasian three
/// uniforms [0, 1] normalised to sum 1. Deterministic for (seed, split, index).
BodyShape random_body_shape(std::uint64_t seed, const std::string& split, int index);
Json body_shape_to_json(const BodyShape& shape);

struct PlannedMotion {
  std::filesystem::path file;
  std::string take;   ///< file stem: the split key
  std::string id;     ///< "<parent folder>-<stem>": unique per file
  std::string split;
};

struct PlannedBody {
  std::string id;     ///< "<split>-b<index>", e.g. "train-b00"
  std::string split;
  int index = 0;
  BodyShape shape;
};

struct PlannedShard {
  int index = 0;      ///< position in the manifest
  int motion = 0;     ///< into DatasetPlan::motions
  int body = 0;       ///< into DatasetPlan::bodies
  int process = 0;    ///< index % process_count: the --shard i/N that writes it
  std::string file;   ///< "<motion id>__<body id>__<layout>__<rig>.npz"
  std::string split;
};

struct DatasetPlan {
  std::vector<PlannedMotion> motions;
  std::vector<PlannedBody> bodies;
  std::vector<PlannedShard> shards;
};

/// Motions (files, in the given order), `shapes` bodies per split, one shard
/// per motion x body of its split (layout and rig name the files).
DatasetPlan plan_dataset(const std::vector<std::filesystem::path>& motion_files, int shapes, std::uint64_t seed,
                         const std::string& layout, const std::string& rig, int process_count,
                         const SplitOptions& options = {});

/// manifest.json: {"format", "version", "settings" (given), "splits"
/// {"rule", "motions" {split: [takes]}, "bodies" {split: [{id, shape,
/// body_shape}]}}, "shards" [{index, file, split, motion, take, motion_file,
/// body, process}]}.
Json manifest_json(const DatasetPlan& plan, const Json& settings);

}  // namespace omc
