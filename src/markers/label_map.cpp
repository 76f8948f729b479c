// Label mapping of real takes onto marker layouts (label_map.hpp).
#include "openmocap/markers/label_map.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/core/text.hpp"

namespace omc {

namespace {

std::string trim(std::string_view s) {
  const auto a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
  return a == std::string_view::npos ? std::string() : std::string(s.substr(a, b - a + 1));
}

bool all_digits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

bool starts_with_ci(std::string_view s, std::string_view p) {
  return s.size() >= p.size() && to_lower(s.substr(0, p.size())) == to_lower(p);
}

}  // namespace

std::string strip_subject_prefix(std::string_view label) {
  const auto colon = label.rfind(':');
  return trim(colon == std::string_view::npos ? label : label.substr(colon + 1));
}

bool is_unlabelled_point(std::string_view label) {
  const std::string s = strip_subject_prefix(label);
  if (s.empty()) return true;
  if (s[0] == '*' && all_digits(std::string_view(s).substr(1))) return true;
  if (starts_with_ci(s, "C_") && all_digits(std::string_view(s).substr(2))) return true;
  if (starts_with_ci(s, "uname*") && all_digits(std::string_view(s).substr(6))) return true;
  for (std::string_view p : {"Unlabeled", "Unlabelled", "Unidentified", "Unnamed"})
    if (starts_with_ci(s, p)) {
      const std::string rest = trim(std::string_view(s).substr(p.size()));
      if (rest.empty() || all_digits(rest) || (rest[0] == '_' && all_digits(std::string_view(rest).substr(1))))
        return true;
    }
  return false;
}

const std::vector<LabelAlias>& builtin_label_aliases() {
  // Only names of the same anatomical landmark: a marker the network was
  // trained on must sit where the alias's marker sits.
  static const std::vector<LabelAlias> table = {
      {"LASI", "LFWT", "Plug-in Gait: left anterior superior iliac spine = CMU left front waist"},
      {"RASI", "RFWT", "Plug-in Gait: right anterior superior iliac spine = CMU right front waist"},
      {"LPSI", "LBWT", "Plug-in Gait: left posterior superior iliac spine = CMU left back waist"},
      {"RPSI", "RBWT", "Plug-in Gait: right posterior superior iliac spine = CMU right back waist"},
      {"RBAK", "RBAC", "Plug-in Gait spelling of the right back (scapula) marker"},
      {"LTIB", "LSHN", "Plug-in Gait: left tibia wand = CMU left shin"},
      {"RTIB", "RSHN", "Plug-in Gait: right tibia wand = CMU right shin"},
      {"LHEL", "LHEE", "SFU/Vicon spelling of the left heel"},
      {"RHEL", "RHEE", "SFU/Vicon spelling of the right heel"},
      {"LHEE", "LHEL", "CMU spelling of the left heel (sfu53)"},
      {"RHEE", "RHEL", "CMU spelling of the right heel (sfu53)"},
  };
  return table;
}

int LabelMap::matched() const {
  return static_cast<int>(std::count_if(input_of_model.begin(), input_of_model.end(), [](int i) { return i >= 0; }));
}

LabelMapFile load_label_map(const std::filesystem::path& path) {
  const std::string src = path.string();
  Json j;
  try {
    j = load_json(path);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error::in_file(src, std::string("label map: ") + e.what());
  }
  if (!j.is_object()) throw Error::in_file(src, "label map: expected a JSON object with \"layout\" and \"map\"");
  LabelMapFile f;
  f.source = src;
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "layout" && it.key() != "map" && it.key() != "ignore" && it.key() != "description")
      throw Error::in_file(src, "label map: unknown key \"" + it.key() + "\" (expected layout, map, ignore, description)");
  if (!j.contains("layout") || !j["layout"].is_string())
    throw Error::in_file(src, "label map: \"layout\" must be a string (the layout name, e.g. cmu41)");
  f.layout = j["layout"].get<std::string>();
  if (j.contains("map")) {
    if (!j["map"].is_object()) throw Error::in_file(src, "label map: \"map\" must be an object {take label: layout marker}");
    for (auto it = j["map"].begin(); it != j["map"].end(); ++it) {
      if (!it.value().is_string())
        throw Error::in_file(src, "label map: map[\"" + it.key() + "\"] must be a string (a layout marker name)");
      f.map.emplace_back(it.key(), it.value().get<std::string>());
    }
  }
  if (j.contains("ignore")) {
    if (!j["ignore"].is_array()) throw Error::in_file(src, "label map: \"ignore\" must be an array of take labels");
    for (size_t i = 0; i < j["ignore"].size(); ++i) {
      if (!j["ignore"][i].is_string())
        throw Error::in_file(src, fmt::format("label map: ignore[{}] must be a string", i));
      f.ignore.push_back(j["ignore"][i].get<std::string>());
    }
  }
  return f;
}

LabelMap map_labels(const std::vector<std::string>& input, const std::vector<std::string>& layout,
                    const LabelMapOptions& options) {
  const int K = static_cast<int>(layout.size()), N = static_cast<int>(input.size());
  std::map<std::string, int> exact, ci;
  for (int k = 0; k < K; ++k) {
    exact.emplace(layout[k], k);
    ci.emplace(to_lower(layout[k]), k);
  }
  const std::string where = options.source.empty() ? std::string("take") : options.source;
  // A map file's targets must be layout markers: a typo would otherwise drop
  // the marker silently.
  if (options.file)
    for (const auto& [from, to] : options.file->map)
      if (!exact.count(to))
        throw Error::in_file(options.file->source,
                             fmt::format("label map: map[\"{}\"] = \"{}\" is no marker of the layout", from, to));
  auto find_in = [](const std::vector<std::string>& keys, const std::string& full, const std::string& stripped) {
    for (size_t i = 0; i < keys.size(); ++i)
      if (keys[i] == full) return static_cast<int>(i);
    for (size_t i = 0; i < keys.size(); ++i)
      if (keys[i] == stripped) return static_cast<int>(i);
    for (size_t i = 0; i < keys.size(); ++i)
      if (to_lower(keys[i]) == to_lower(full) || to_lower(keys[i]) == to_lower(stripped)) return static_cast<int>(i);
    return -1;
  };
  std::vector<std::string> map_keys;
  if (options.file)
    for (const auto& e : options.file->map) map_keys.push_back(e.first);

  LabelMap m;
  m.input_of_model.assign(K, -1);
  m.how.assign(K, "");
  std::vector<int> target(N, -1);
  std::vector<std::string> how(N);
  for (int i = 0; i < N; ++i) {
    const std::string full = trim(input[i]);
    const std::string s = strip_subject_prefix(input[i]);
    if (options.file && find_in(options.file->ignore, full, s) >= 0) {
      m.ignored.push_back(input[i]);
      continue;
    }
    if (options.file) {
      const int e = find_in(map_keys, full, s);
      if (e >= 0) {
        target[i] = exact.at(options.file->map[e].second);
        how[i] = "map";
        continue;
      }
    }
    if (auto it = exact.find(s); it != exact.end()) {
      target[i] = it->second;
      how[i] = s == full ? "exact" : "prefix";
      continue;
    }
    if (auto it = ci.find(to_lower(s)); it != ci.end()) {
      target[i] = it->second;
      how[i] = "case";
      continue;
    }
    if (options.aliases) {
      for (const auto& a : builtin_label_aliases())
        if (to_lower(a.alias) == to_lower(s))
          if (auto it = exact.find(a.marker); it != exact.end()) {
            target[i] = it->second;
            how[i] = std::string("alias ") + a.alias;
            break;
          }
      if (target[i] >= 0) continue;
    }
    if (is_unlabelled_point(input[i]))
      m.unlabelled.push_back(input[i]);
    else
      m.unknown.push_back(input[i]);
  }
  for (int i = 0; i < N; ++i) {
    const int k = target[i];
    if (k < 0) {
      m.extra.push_back(input[i]);
      continue;
    }
    if (m.input_of_model[k] >= 0) {
      const int o = m.input_of_model[k];
      throw Error::in_file(where, fmt::format("labels \"{}\" and \"{}\" both map onto marker {} ({}, {}): give a "
                                              "--label-map that ignores one of them",
                                              input[o], input[i], layout[k], how[o], how[i]));
    }
    m.input_of_model[k] = i;
    m.how[k] = how[i];
  }
  for (int k = 0; k < K; ++k)
    if (m.input_of_model[k] < 0) m.missing.push_back(layout[k]);
  return m;
}

std::vector<LayoutFit> fit_builtin_layouts(const std::vector<std::string>& labels) {
  std::vector<LayoutFit> fits;
  for (const auto& name : MarkerLayout::builtin_names()) {
    const MarkerLayout l = MarkerLayout::builtin(name);
    LayoutFit f;
    f.layout = l.name();
    f.size = l.size();
    try {
      f.matched = map_labels(labels, l.names()).matched();
    } catch (const Error&) {
      // Duplicates onto this layout: it still fits (the error comes when it is used).
      f.matched = 0;
      std::vector<bool> seen(l.size(), false);
      for (const auto& s : labels)
        if (auto k = l.find(strip_subject_prefix(s)); k && !seen[*k]) {
          seen[*k] = true;
          ++f.matched;
        }
    }
    fits.push_back(f);
  }
  std::sort(fits.begin(), fits.end(), [](const LayoutFit& a, const LayoutFit& b) {
    return a.matched != b.matched ? a.matched > b.matched : a.layout < b.layout;
  });
  return fits;
}

}  // namespace omc
