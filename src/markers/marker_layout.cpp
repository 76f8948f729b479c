#include "openmocap/markers/marker_layout.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <set>

#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"

namespace omc {
namespace {

Vec3 read_vec3(const Json& j, const std::string& key, const std::string& file, const std::string& ctx,
               const Vec3& fallback) {
  if (!j.contains(key)) return fallback;
  const Json& a = j.at(key);
  if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number())
    throw Error::in_file(file, fmt::format("{}: '{}' must be an array of three numbers", ctx, key));
  Vec3 v(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
  if (!v.allFinite()) throw Error::in_file(file, fmt::format("{}: '{}' is not finite", ctx, key));
  return v;
}

}  // namespace

std::string mirror_joint_name(const std::string& n) {
  auto swap_prefix = [&](const std::string& a, const std::string& b) -> std::optional<std::string> {
    if (n.rfind(a, 0) == 0) return b + n.substr(a.size());
    return std::nullopt;
  };
  if (auto s = swap_prefix("Left", "Right")) return *s;
  if (auto s = swap_prefix("Right", "Left")) return *s;
  if (n == "LHipJoint") return "RHipJoint";
  if (n == "RHipJoint") return "LHipJoint";
  if (n == "LThumb") return "RThumb";
  if (n == "RThumb") return "LThumb";
  return n;
}

MarkerLayout MarkerLayout::load(const std::filesystem::path& path) {
  const std::string file = path.string();
  const Json j = load_json(path);
  MarkerLayout layout;
  layout.name_ = json_get<std::string>(j, "name", file);
  if (j.contains("description")) layout.description_ = j.at("description").get<std::string>();
  if (!j.contains("markers") || !j.at("markers").is_array())
    throw Error::in_file(file, "missing array 'markers'");

  // First pass: the explicitly described markers.
  std::vector<MarkerSpec> specs;
  std::vector<std::pair<std::string, std::string>> mirrored;  // name, source
  for (size_t i = 0; i < j.at("markers").size(); ++i) {
    const Json& m = j.at("markers")[i];
    const std::string ctx = fmt::format("markers[{}]", i);
    MarkerSpec spec;
    spec.name = json_get<std::string>(m, "name", file, ctx);
    const std::string mctx = fmt::format("marker '{}'", spec.name);
    if (m.contains("mirror")) {
      mirrored.emplace_back(spec.name, m.at("mirror").get<std::string>());
      continue;
    }
    if (m.contains("description")) spec.description = m.at("description").get<std::string>();
    spec.landmark.at = json_get<std::string>(m, "at", file, mctx);
    if (m.contains("toward")) spec.landmark.toward = m.at("toward").get<std::string>();
    if (m.contains("t")) spec.landmark.t = json_get<double>(m, "t", file, mctx);
    spec.landmark.shift = read_vec3(m, "shift", file, mctx, Vec3::Zero());
    Vec3 dir = read_vec3(m, "dir", file, mctx, Vec3::Zero());
    if (dir.norm() < 1e-9) throw Error::in_file(file, mctx + ": 'dir' must be a non-zero direction");
    spec.landmark.dir = dir.normalized();
    spec.segments = json_get<std::vector<std::string>>(m, "segments", file, mctx);
    if (spec.segments.empty()) throw Error::in_file(file, mctx + ": 'segments' is empty");
    specs.push_back(std::move(spec));
  }
  // Second pass: mirror images (X negated, sides of joint names swapped).
  for (const auto& entry : mirrored) {
    const std::string& name = entry.first;
    const std::string& source = entry.second;
    auto it = std::find_if(specs.begin(), specs.end(), [&](const MarkerSpec& s) { return s.name == source; });
    if (it == specs.end())
      throw Error::in_file(file, fmt::format("marker '{}' mirrors unknown marker '{}'", name, source));
    MarkerSpec spec = *it;
    spec.name = name;
    spec.description = "mirror of " + source + ": " + it->description;
    spec.landmark.at = mirror_joint_name(spec.landmark.at);
    spec.landmark.toward = mirror_joint_name(spec.landmark.toward);
    spec.landmark.shift.x() *= -1;
    spec.landmark.dir.x() *= -1;
    for (auto& s : spec.segments) s = mirror_joint_name(s);
    spec.mirror = source;
    it->mirror = name;
    specs.push_back(std::move(spec));
  }
  // Order: as listed in "order" when given (the file order of real takes).
  if (j.contains("order")) {
    auto order = json_get<std::vector<std::string>>(j, "order", file);
    if (order.size() != specs.size())
      throw Error::in_file(file, fmt::format("'order' lists {} names but {} markers are defined", order.size(),
                                             specs.size()));
    std::vector<MarkerSpec> sorted;
    for (const auto& n : order) {
      auto it = std::find_if(specs.begin(), specs.end(), [&](const MarkerSpec& s) { return s.name == n; });
      if (it == specs.end()) throw Error::in_file(file, fmt::format("'order' names unknown marker '{}'", n));
      sorted.push_back(*it);
    }
    specs = std::move(sorted);
  }
  std::set<std::string> seen;
  for (const auto& s : specs)
    if (!seen.insert(s.name).second) throw Error::in_file(file, fmt::format("marker '{}' is defined twice", s.name));
  layout.markers_ = std::move(specs);
  for (const auto& r : json_get<std::vector<std::string>>(j, "reference_markers", file)) {
    auto idx = layout.find(r);
    if (!idx) throw Error::in_file(file, fmt::format("reference marker '{}' is not in the layout", r));
    layout.reference_.push_back(*idx);
  }
  if (layout.reference_.size() < 3)
    throw Error::in_file(file, "at least three reference markers are needed for alignment");
  return layout;
}

MarkerLayout MarkerLayout::builtin(std::string_view name_or_path) {
  std::filesystem::path p(name_or_path);
  if (p.extension() == ".json") return load(p);
  auto file = assets_dir() / "layouts" / (std::string(name_or_path) + ".json");
  if (!std::filesystem::exists(file))
    throw Error(fmt::format("unknown marker layout '{}' (shipped layouts: {}; or give a .json file)", name_or_path,
                            fmt::join(builtin_names(), ", ")));
  return load(file);
}

std::vector<std::string> MarkerLayout::builtin_names() {
  std::vector<std::string> names;
  std::error_code ec;
  for (auto& e : std::filesystem::directory_iterator(assets_dir() / "layouts", ec))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> MarkerLayout::names() const {
  std::vector<std::string> n;
  for (const auto& m : markers_) n.push_back(m.name);
  return n;
}

std::optional<int> MarkerLayout::find(std::string_view name) const {
  for (int i = 0; i < size(); ++i)
    if (markers_[i].name == name) return i;
  return std::nullopt;
}

int MarkerLayout::mirror_index(int i) const {
  if (markers_[i].mirror.empty()) return i;
  return find(markers_[i].mirror).value_or(i);
}

}  // namespace omc
