#include "openmocap/solver/model_config.hpp"

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/solver/alignment.hpp"

namespace omc {

std::vector<Vec3> SolverConfig::reference_markers() const {
  std::vector<Vec3> r;
  r.reserve(reference_indices.size());
  for (int i : reference_indices) r.push_back(rest_markers.at(static_cast<size_t>(i)));
  return r;
}

void SolverConfig::validate() const {
  auto fail = [](const std::string& m) { throw Error("solver config: " + m); };
  if (width <= 0 || heads <= 0 || width % heads != 0)
    fail("width " + std::to_string(width) + " is not a positive multiple of heads " +
         std::to_string(heads));
  if (depth < 0 || rot_depth < 0 || mlp_ratio <= 0) fail("depth, rot_depth >= 0 and mlp_ratio > 0");
  const int K = num_markers(), J = num_joints();
  if (K <= 0 || J <= 0) fail("no marker or joint names");
  if (static_cast<int>(parents.size()) != J) fail("parents has " + std::to_string(parents.size()) +
                                                  " entries, joints " + std::to_string(J));
  for (int j = 0; j < J; ++j)
    if (parents[j] >= j || parents[j] < -1) fail("parent of joint " + std::to_string(j) + " is not an earlier joint");
  if (static_cast<int>(rest_markers.size()) != K)
    fail("rest_markers has " + std::to_string(rest_markers.size()) + " points, markers " +
         std::to_string(K));
  if (reference_indices.size() < 3) fail("fewer than 3 reference markers");
  for (int i : reference_indices)
    if (i < 0 || i >= K) fail("reference index " + std::to_string(i) + " out of range");
  if (rotation_relative) {
    if (static_cast<int>(marker_anchors.size()) != K)
      fail("rotation_relative needs marker_anchors for the " + std::to_string(K) + " markers, has " +
           std::to_string(marker_anchors.size()));
    for (int k = 0; k < K; ++k)
      if (marker_anchors[k] < 0 || marker_anchors[k] >= J)
        fail("marker_anchors entry " + std::to_string(marker_anchors[k]) + " of marker " + marker_names[k] +
             " is not a joint index");
  }
  if (rotation_joint_markers && !rotation_relative) fail("rotation_joint_markers needs rotation_relative");
  if (!std::isfinite(keep_visible_m) || keep_visible_m < 0)
    fail("keep_visible_m " + std::to_string(keep_visible_m) + " is not a distance >= 0");
}

void SolverConfig::set_relative_rotation_inputs(const MarkerLayout& l) {
  if (l.names() != marker_names)
    throw Error("solver config: layout " + l.name() + " does not have the model's markers");
  marker_anchors.clear();
  for (const auto& m : l.markers()) {
    if (m.segments.empty()) throw Error("solver config: marker " + m.name + " of layout " + l.name() + " has no segments");
    auto it = std::find(joint_names.begin(), joint_names.end(), m.segments.front());
    if (it == joint_names.end())
      throw Error("solver config: segment '" + m.segments.front() + "' of marker " + m.name + " (layout " +
                  l.name() + ") is not a joint of the skeleton");
    marker_anchors.push_back(static_cast<int>(it - joint_names.begin()));
  }
  rotation_relative = true;
}

void SolverConfig::set_layout(const MarkerLayout& l, const std::vector<Vec3>& rest) {
  layout = l.name();
  marker_names = l.names();
  reference_indices = l.reference_indices();
  if (static_cast<int>(rest.size()) != l.size())
    throw Error("solver config: " + std::to_string(rest.size()) + " rest markers for layout " +
                l.name() + " with " + std::to_string(l.size()));
  Vec3 c = median_centre(rest);
  rest_markers.resize(rest.size());
  for (size_t i = 0; i < rest.size(); ++i) rest_markers[i] = rest[i] - c;
}

Json SolverConfig::to_json() const {
  Json j;
  j["width"] = width;
  j["depth"] = depth;
  j["heads"] = heads;
  j["mlp_ratio"] = mlp_ratio;
  j["rot_depth"] = rot_depth;
  j["use_joint_tokens"] = use_joint_tokens;
  j["marker_residual"] = marker_residual;
  j["rotation_relative"] = rotation_relative;
  if (rotation_relative) j["marker_anchors"] = marker_anchors;
  j["rotation_joint_markers"] = rotation_joint_markers;
  j["keep_visible_m"] = keep_visible_m;
  j["K"] = num_markers();
  j["J"] = num_joints();
  j["layout"] = layout;
  j["marker_names"] = marker_names;
  j["joint_names"] = joint_names;
  j["parents"] = parents;
  j["reference_indices"] = reference_indices;
  std::vector<std::string> ref_names;
  for (int i : reference_indices)
    ref_names.push_back(i >= 0 && i < num_markers() ? marker_names[i] : std::string());
  j["reference_names"] = ref_names;
  Json rm = Json::array();
  for (const auto& p : rest_markers) rm.push_back({p.x(), p.y(), p.z()});
  j["rest_markers"] = rm;
  Json ref = Json::array();
  for (int i : reference_indices)
    if (i >= 0 && i < static_cast<int>(rest_markers.size())) {
      const auto& p = rest_markers[i];
      ref.push_back({p.x(), p.y(), p.z()});
    }
  j["reference_markers"] = ref;
  return j;
}

SolverConfig SolverConfig::from_json(const Json& j, const std::string& file) {
  SolverConfig c;
  const std::string ctx = "architecture";
  c.width = json_get<int>(j, "width", file, ctx);
  c.depth = json_get<int>(j, "depth", file, ctx);
  c.heads = json_get<int>(j, "heads", file, ctx);
  c.mlp_ratio = json_get<int>(j, "mlp_ratio", file, ctx);
  c.rot_depth = json_get<int>(j, "rot_depth", file, ctx);
  c.use_joint_tokens = json_get<bool>(j, "use_joint_tokens", file, ctx);
  c.marker_residual = j.value("marker_residual", true);
  c.rotation_relative = j.contains("rotation_relative") && json_get<bool>(j, "rotation_relative", file, ctx);
  if (c.rotation_relative) c.marker_anchors = json_get<std::vector<int>>(j, "marker_anchors", file, ctx);
  c.rotation_joint_markers =
      j.contains("rotation_joint_markers") && json_get<bool>(j, "rotation_joint_markers", file, ctx);
  c.keep_visible_m = j.contains("keep_visible_m") ? json_get<double>(j, "keep_visible_m", file, ctx) : 0.0;
  c.layout = json_get<std::string>(j, "layout", file, ctx);
  c.marker_names = json_get<std::vector<std::string>>(j, "marker_names", file, ctx);
  c.joint_names = json_get<std::vector<std::string>>(j, "joint_names", file, ctx);
  c.parents = json_get<std::vector<int>>(j, "parents", file, ctx);
  c.reference_indices = json_get<std::vector<int>>(j, "reference_indices", file, ctx);
  auto rm = json_get<std::vector<std::vector<double>>>(j, "rest_markers", file, ctx);
  for (const auto& p : rm) {
    if (p.size() != 3) throw_json_error(file, "rest_markers entries must have 3 numbers");
    c.rest_markers.emplace_back(p[0], p[1], p[2]);
  }
  if (j.contains("K") && j["K"].get<int>() != c.num_markers())
    throw_json_error(file, "K disagrees with marker_names");
  if (j.contains("J") && j["J"].get<int>() != c.num_joints())
    throw_json_error(file, "J disagrees with joint_names");
  try {
    c.validate();
  } catch (const Error& e) {
    throw_json_error(file, e.message());
  }
  return c;
}

Json ModelCard::to_json() const {
  Json j;
  j["format"] = "openmocap-solver";
  j["version"] = 1;
  j["architecture"] = config.to_json();
  j["data"] = data;
  j["command"] = command;
  j["training_time_s"] = training_time_s;
  j["metrics"] = metrics;
  j["extra"] = extra;
  if (!segment_refine.empty()) j["segment_refine"] = segment_refine.to_json();
  if (mirror_rotation) j["mirror_rotation"] = true;
  return j;
}

ModelCard ModelCard::from_json(const Json& j, const std::string& file) {
  ModelCard c;
  if (!j.is_object() || !j.contains("architecture"))
    throw_json_error(file, "missing key 'architecture' (not a solver model card)");
  c.config = SolverConfig::from_json(j["architecture"], file);
  c.data = j.value("data", Json::object());
  c.command = j.value("command", std::string());
  c.training_time_s = j.value("training_time_s", 0.0);
  c.metrics = j.value("metrics", Json::object());
  c.extra = j.value("extra", Json::object());
  if (j.contains("segment_refine")) c.segment_refine = SegmentRefineConfig::from_json(j["segment_refine"], file);
  if (j.contains("mirror_rotation")) {
    if (!j["mirror_rotation"].is_boolean()) throw_json_error(file, "'mirror_rotation' is not true or false");
    c.mirror_rotation = j["mirror_rotation"].get<bool>();
  }
  return c;
}

std::vector<Vec3> card_rest_joints(const ModelCard& card, const std::string& file) {
  const int J = card.config.num_joints();
  const Json& r = card.extra.contains("rest_joints") ? card.extra["rest_joints"] : Json();
  if (!r.is_array() || static_cast<int>(r.size()) != J)
    throw_json_error(file, "extra.rest_joints is missing or does not hold the " + std::to_string(J) +
                               " joints of the skeleton");
  std::vector<Vec3> out;
  out.reserve(static_cast<size_t>(J));
  for (size_t j = 0; j < r.size(); ++j) {
    const Json& p = r[j];
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
      throw_json_error(file, "extra.rest_joints[" + std::to_string(j) + "] is not 3 numbers");
    out.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    if (!out.back().allFinite()) throw_json_error(file, "extra.rest_joints[" + std::to_string(j) + "] is not finite");
  }
  return out;
}

std::filesystem::path model_weights_path(const std::filesystem::path& dir) { return dir / "model.npz"; }
std::filesystem::path model_card_path(const std::filesystem::path& dir) { return dir / "model.json"; }

void write_model_files(const std::filesystem::path& dir, const ModelCard& card,
                       const NpzArchive& weights) {
  card.config.validate();
  std::filesystem::create_directories(dir);
  NpzArchive all = weights;
  const auto& c = card.config;
  std::vector<float> rm;
  for (const auto& p : c.rest_markers)
    for (int a = 0; a < 3; ++a) rm.push_back(static_cast<float>(p[a]));
  all["rest_markers"] = NpyArray::from_floats({c.rest_markers.size(), 3}, rm.data());
  std::vector<std::int32_t> ri(c.reference_indices.begin(), c.reference_indices.end());
  all["reference_indices"] = NpyArray::from_int32({ri.size()}, ri.data());
  write_npz(model_weights_path(dir), all, true);
  save_json(model_card_path(dir), card.to_json());
}

ModelFiles read_model_files(const std::filesystem::path& dir) {
  ModelFiles f;
  auto card = model_card_path(dir), npz = model_weights_path(dir);
  if (!std::filesystem::exists(card))
    throw Error::in_file(card.string(), "solver model card not found (expected model.json beside model.npz)");
  if (!std::filesystem::exists(npz))
    throw Error::in_file(npz.string(), "solver weights not found");
  f.card = ModelCard::from_json(load_json(card), card.string());
  f.weights = read_npz(npz);
  return f;
}

}  // namespace omc
