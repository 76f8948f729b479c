#include "openmocap/dataset/shard.hpp"

#include <fmt/format.h>

#include "openmocap/core/error.hpp"

namespace omc {

namespace {

using Shape = std::vector<std::size_t>;
std::size_t sz(int v) { return static_cast<std::size_t>(v); }

std::string shape_text(const Shape& s) {
  std::string out = "(";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? "," : "") + std::to_string(s[i]);
  return out + ")";
}

const NpyArray& need(const NpzArchive& npz, const std::string& key, const std::string& name) {
  auto it = npz.find(key);
  if (it == npz.end()) throw Error::in_file(name, "shard: missing key '" + key + "'");
  return it->second;
}

void expect_dtype(const NpyArray& a, const std::string& key, const std::string& name, const std::string& dtype) {
  bool ok = a.dtype == dtype || (dtype == "|u1" && a.dtype == "<u1");
  if (dtype == "<U" ) ok = a.dtype.rfind("<U", 0) == 0;
  if (!ok) throw Error::in_file(name, "shard: key '" + key + "' has dtype " + a.dtype + ", expected " + dtype);
}

void expect_shape(const NpyArray& a, const std::string& key, const std::string& name, const Shape& shape) {
  if (a.shape != shape)
    throw Error::in_file(name, "shard: key '" + key + "' has shape " + shape_text(a.shape) + ", expected " +
                                   shape_text(shape));
}

}  // namespace

const std::vector<std::string>& shard_keys() {
  static const std::vector<std::string> keys = {
      "M1",      "M",      "J_t",     "J_R",         "visible",      "ray_occluded", "shifted",      "cameras", "J_local",
      "root_t",  "parents", "rest_joints", "rest_markers", "joint_names", "marker_names", "fps", "body_shape", "meta"};
  return keys;
}

void Shard::allocate(int f, int k, int j) {
  frames = f, markers = k, joints = j;
  const std::size_t fk = sz(f) * sz(k), fj = sz(f) * sz(j);
  M1.assign(fk * 3, 0.f);
  M.assign(fk * 3, 0.f);
  J_t.assign(fj * 3, 0.f);
  J_R.assign(fj * 9, 0.f);
  visible.assign(fk, 0);
  ray_occluded.assign(fk, 0);
  shifted.assign(fk, 0);
  cameras.assign(fk, 0);
  J_local.assign(fj * 4, 0.f);
  root_t.assign(sz(f) * 3, 0.f);
  parents.assign(sz(j), -1);
  rest_joints.assign(sz(j) * 3, 0.f);
  rest_markers.assign(sz(k) * 3, 0.f);
  joint_names.assign(sz(j), "");
  marker_names.assign(sz(k), "");
}

void Shard::check(const std::string& name) const {
  const std::size_t fk = sz(frames) * sz(markers), fj = sz(frames) * sz(joints);
  auto chk = [&](const char* key, std::size_t have, std::size_t want) {
    if (have != want)
      throw Error::in_file(name, fmt::format("shard: '{}' has {} values, expected {} (F={}, K={}, J={})", key, have,
                                             want, frames, markers, joints));
  };
  chk("M1", M1.size(), fk * 3);
  chk("M", M.size(), fk * 3);
  chk("J_t", J_t.size(), fj * 3);
  chk("J_R", J_R.size(), fj * 9);
  chk("visible", visible.size(), fk);
  chk("ray_occluded", ray_occluded.size(), fk);
  chk("shifted", shifted.size(), fk);
  chk("cameras", cameras.size(), fk);
  chk("J_local", J_local.size(), fj * 4);
  chk("root_t", root_t.size(), sz(frames) * 3);
  chk("parents", parents.size(), sz(joints));
  chk("rest_joints", rest_joints.size(), sz(joints) * 3);
  chk("rest_markers", rest_markers.size(), sz(markers) * 3);
  chk("joint_names", joint_names.size(), sz(joints));
  chk("marker_names", marker_names.size(), sz(markers));
}

double Shard::occluded_fraction() const {
  if (visible.empty()) return 0.0;
  std::size_t hidden = 0;
  for (auto v : visible) hidden += v ? 0 : 1;
  return double(hidden) / double(visible.size());
}

std::vector<double> Shard::frame_occluded_fraction() const {
  std::vector<double> out(sz(frames), 0.0);
  if (markers == 0) return out;
  for (int f = 0; f < frames; ++f) {
    int hidden = 0;
    for (int k = 0; k < markers; ++k) hidden += visible[sz(f) * sz(markers) + sz(k)] ? 0 : 1;
    out[sz(f)] = double(hidden) / markers;
  }
  return out;
}

NpzArchive shard_to_npz(const Shard& s) {
  s.check();
  const std::size_t F = sz(s.frames), K = sz(s.markers), J = sz(s.joints);
  NpzArchive a;
  a["M1"] = NpyArray::from_floats({F, K, 3}, s.M1.data());
  a["M"] = NpyArray::from_floats({F, K, 3}, s.M.data());
  a["J_t"] = NpyArray::from_floats({F, J, 3}, s.J_t.data());
  a["J_R"] = NpyArray::from_floats({F, J, 3, 3}, s.J_R.data());
  a["visible"] = NpyArray::from_uint8({F, K}, s.visible.data());
  a["ray_occluded"] = NpyArray::from_uint8({F, K}, s.ray_occluded.data());
  a["shifted"] = NpyArray::from_uint8({F, K}, s.shifted.data());
  a["cameras"] = NpyArray::from_uint8({F, K}, s.cameras.data());
  a["J_local"] = NpyArray::from_floats({F, J, 4}, s.J_local.data());
  a["root_t"] = NpyArray::from_floats({F, 3}, s.root_t.data());
  a["parents"] = NpyArray::from_int32({J}, s.parents.data());
  a["rest_joints"] = NpyArray::from_floats({J, 3}, s.rest_joints.data());
  a["rest_markers"] = NpyArray::from_floats({K, 3}, s.rest_markers.data());
  // <U16 and <U8 as documented; wider only if a name needs it.
  a["joint_names"] = NpyArray::from_strings({J}, s.joint_names, 16);
  a["marker_names"] = NpyArray::from_strings({K}, s.marker_names, 8);
  a["fps"] = NpyArray::scalar(s.fps);
  a["body_shape"] = NpyArray::from_floats({s.body_shape.size()}, s.body_shape.data());
  a["meta"] = NpyArray::from_strings({}, {s.meta.dump()});
  return a;
}

Shard shard_from_npz(const NpzArchive& npz, const std::string& name) {
  Shard s;
  const auto& m1 = need(npz, "M1", name);
  expect_dtype(m1, "M1", name, "<f4");
  if (m1.shape.size() != 3 || m1.shape[2] != 3)
    throw Error::in_file(name, "shard: key 'M1' has shape " + shape_text(m1.shape) + ", expected (F,K,3)");
  const auto& jt = need(npz, "J_t", name);
  expect_dtype(jt, "J_t", name, "<f4");
  if (jt.shape.size() != 3 || jt.shape[2] != 3 || jt.shape[0] != m1.shape[0])
    throw Error::in_file(name, "shard: key 'J_t' has shape " + shape_text(jt.shape) + ", expected (F,J,3)");
  const std::size_t F = m1.shape[0], K = m1.shape[1], J = jt.shape[1];
  s.allocate(int(F), int(K), int(J));
  auto floats = [&](const char* key, const Shape& shape, std::vector<float>& out) {
    const auto& a = need(npz, key, name);
    expect_dtype(a, key, name, "<f4");
    expect_shape(a, key, name, shape);
    out = a.to_floats();
  };
  auto bytes = [&](const char* key, std::vector<std::uint8_t>& out) {
    const auto& a = need(npz, key, name);
    expect_dtype(a, key, name, "|u1");
    expect_shape(a, key, name, {F, K});
    out.assign(a.data.begin(), a.data.end());
  };
  auto strings = [&](const char* key, const Shape& shape) {
    const auto& a = need(npz, key, name);
    expect_dtype(a, key, name, "<U");
    expect_shape(a, key, name, shape);
    return a.to_strings();
  };
  floats("M1", {F, K, 3}, s.M1);
  floats("M", {F, K, 3}, s.M);
  floats("J_t", {F, J, 3}, s.J_t);
  floats("J_R", {F, J, 3, 3}, s.J_R);
  bytes("visible", s.visible);
  bytes("ray_occluded", s.ray_occluded);
  bytes("shifted", s.shifted);
  bytes("cameras", s.cameras);
  floats("J_local", {F, J, 4}, s.J_local);
  floats("root_t", {F, 3}, s.root_t);
  {
    const auto& a = need(npz, "parents", name);
    expect_dtype(a, "parents", name, "<i4");
    expect_shape(a, "parents", name, {J});
    auto v = a.to_ints();
    s.parents.assign(v.begin(), v.end());
  }
  floats("rest_joints", {J, 3}, s.rest_joints);
  floats("rest_markers", {K, 3}, s.rest_markers);
  s.joint_names = strings("joint_names", {J});
  s.marker_names = strings("marker_names", {K});
  {
    std::vector<float> fps;
    floats("fps", {}, fps);
    s.fps = fps.at(0);
  }
  {
    const auto& a = need(npz, "body_shape", name);
    expect_dtype(a, "body_shape", name, "<f4");
    if (a.shape.size() != 1) throw Error::in_file(name, "shard: key 'body_shape' is not 1-d");
    s.body_shape = a.to_floats();
  }
  {
    auto meta = strings("meta", {});
    try {
      s.meta = Json::parse(meta.at(0));
    } catch (const Json::exception& e) {
      throw Error::in_file(name, std::string("shard: key 'meta' is not JSON: ") + e.what());
    }
  }
  return s;
}

void write_shard(const std::filesystem::path& path, const Shard& shard, bool compress) {
  write_npz(path, shard_to_npz(shard), compress);
}

Shard read_shard(const std::filesystem::path& path) { return shard_from_npz(read_npz(path), path.string()); }

ShardReader::ShardReader(const std::filesystem::path& dir) : dir_(dir) {
  const auto path = dir / "manifest.json";
  if (!std::filesystem::exists(path)) throw Error::in_file(path.string(), "dataset: no manifest.json in the folder");
  manifest_ = load_json(path);
  if (!manifest_.contains("shards") || !manifest_["shards"].is_array())
    throw_json_error(path.string(), "missing array 'shards'");
  for (const auto& e : manifest_["shards"]) {
    ShardEntry s;
    s.file = json_get<std::string>(e, "file", path.string(), "a shard entry");
    s.split = json_get<std::string>(e, "split", path.string(), "shard " + s.file);
    s.motion = json_get<std::string>(e, "motion", path.string(), "shard " + s.file);
    s.body = json_get<std::string>(e, "body", path.string(), "shard " + s.file);
    s.info = e;
    entries_.push_back(std::move(s));
  }
}

std::vector<int> ShardReader::split(const std::string& name) const {
  std::vector<int> out;
  for (int i = 0; i < size(); ++i)
    if (entries_[sz(i)].split == name) out.push_back(i);
  return out;
}

bool ShardReader::exists(int i) const { return std::filesystem::exists(dir_ / entries_.at(sz(i)).file); }

Shard ShardReader::load(int i) const {
  const auto path = dir_ / entries_.at(sz(i)).file;
  if (!std::filesystem::exists(path))
    throw Error::in_file(path.string(), "dataset: shard listed in manifest.json is missing (run every --shard i/N)");
  return read_shard(path);
}

}  // namespace omc
