#pragma once
// One dataset shard: one sequence x body x marker configuration x rig, as
// the typed arrays of the npz keys of ARCHITECTURE.md "Dataset shard"
// (docs/FORMATS.md "## Dataset shards and manifest"). Written atomically
// with write_npz; read back with read_npz, every key's dtype and shape
// checked.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/core/npz.hpp"

namespace omc {

/// F frames, K markers, J joints, S shape parameters. Arrays are flat,
/// C order (frame-major), float32 as in the npz.
struct Shard {
  int frames = 0, markers = 0, joints = 0;
  std::vector<float> M1;              ///< F*K*3, occluded = (0,0,0), shifted where `shifted`
  std::vector<float> M;               ///< F*K*3 clean markers
  std::vector<float> J_t;             ///< F*J*3 world joint positions
  std::vector<float> J_R;             ///< F*J*3*3 world rotations (bone frame to world), row-major
  std::vector<std::uint8_t> visible;       ///< F*K, 1 observed in M1
  std::vector<std::uint8_t> ray_occluded;  ///< F*K, 1 hidden by ray tracing (before random occlusion)
  std::vector<std::uint8_t> shifted;       ///< F*K, 1 shift noise added
  std::vector<std::uint8_t> cameras;       ///< F*K, cameras that saw the marker (saturated at 255)
  std::vector<float> J_local;         ///< F*J*4 local rotations, quaternion w, x, y, z
  std::vector<float> root_t;          ///< F*3 root translation
  std::vector<std::int32_t> parents;  ///< J, -1 for the root
  std::vector<float> rest_joints;     ///< J*3 this body's T-pose joints
  std::vector<float> rest_markers;    ///< K*3 this body's T-pose markers
  std::vector<std::string> joint_names;   ///< J (<U16)
  std::vector<std::string> marker_names;  ///< K (<U8)
  float fps = 120.f;
  std::vector<float> body_shape;      ///< S
  Json meta = Json::object();         ///< 0-d <U string in the npz

  /// Resizes every per-frame array for F, K, J (zero-filled).
  void allocate(int frames, int markers, int joints);
  /// Throws omc::Error naming `name` and the key when a size disagrees.
  void check(const std::string& name = "shard") const;
  /// Fraction of the F*K samples not visible (0 when empty).
  double occluded_fraction() const;
  /// Per frame, the fraction of markers not visible (F values).
  std::vector<double> frame_occluded_fraction() const;
};

/// The npz keys, in the order of the ARCHITECTURE.md table.
const std::vector<std::string>& shard_keys();

/// Shard -> npz arrays (exactly shard_keys(), documented dtypes and shapes).
NpzArchive shard_to_npz(const Shard& shard);
/// npz arrays -> Shard; throws omc::Error naming `name`, the key, and the
/// expected dtype or shape, when a key is missing or malformed.
Shard shard_from_npz(const NpzArchive& npz, const std::string& name = "shard");

/// write_npz(shard_to_npz(shard)) atomically (temporary file + rename).
void write_shard(const std::filesystem::path& path, const Shard& shard, bool compress = true);
Shard read_shard(const std::filesystem::path& path);

struct ShardEntry {
  std::string file;   ///< relative to the dataset folder
  std::string split;  ///< "train", "val" or "test"
  std::string motion, body;
  Json info;          ///< the manifest's whole entry
};

/// Reads a dataset folder through its manifest.json and loads shards back
/// into typed arrays. Cheap to construct (the manifest only).
class ShardReader {
 public:
  /// Throws omc::Error when the folder has no manifest.json or it is malformed.
  explicit ShardReader(const std::filesystem::path& dir);
  const std::filesystem::path& dir() const { return dir_; }
  const Json& manifest() const { return manifest_; }
  const std::vector<ShardEntry>& entries() const { return entries_; }
  /// Indices of the entries of one split ("train", "val", "test").
  std::vector<int> split(const std::string& name) const;
  int size() const { return static_cast<int>(entries_.size()); }
  /// Loads entry i (throws omc::Error when the file is missing: e.g. a
  /// --shard i/N run that has not finished).
  Shard load(int i) const;
  bool exists(int i) const;

 private:
  std::filesystem::path dir_;
  Json manifest_;
  std::vector<ShardEntry> entries_;
};

}  // namespace omc
