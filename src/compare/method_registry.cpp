// The registry of `openmocap compare` methods and the --solvers syntax.
#include "openmocap/compare/method_registry.hpp"

#include <fmt/format.h>

#include <cctype>
#include <set>

#include "methods.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/solver/take_solve.hpp"

namespace omc {

namespace compare_detail {

std::filesystem::path model_folder(const MethodSpec& spec, const MethodSettings& settings, bool default_allowed) {
  std::filesystem::path dir = spec.arg;
  if (dir.empty()) {
    if (!default_allowed)
      throw Error(fmt::format("compare: method '{}' needs a model folder: {}=DIR", spec.label, spec.label));
    dir = settings.default_model.empty() ? default_model_dir() : settings.default_model;
  }
  if (!std::filesystem::exists(model_card_path(dir)))
    throw Error::in_file(dir.string(), fmt::format("compare: method '{}': no model here (model.json)", spec.label));
  return dir;
}

}  // namespace compare_detail

namespace {

using compare_detail::make_ik;
using compare_detail::make_learned;

MethodKind learned(const std::string& arch, const std::string& group, const std::string& what, bool has_default) {
  return MethodKind{arch, group, false,
                    what + (has_default ? " (ARG: model folder; default models/default)" : " (ARG: model folder)"),
                    [arch](const MethodSpec& s, const MethodSettings& m) { return make_learned(arch, s, m); }};
}

bool valid_name(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.' || c == '+')) return false;
  return true;
}

}  // namespace

const std::vector<MethodKind>& method_kinds() {
  // One entry per method; new methods (neighbour fill + net, hybrid) plug in here.
  static const std::vector<MethodKind> kinds = {
      learned("openmocap", "reference", "the OpenMoCap solver, Eigen inference", true),
      learned("denoiser", "", "Holden 2018 denoiser MLP (libtorch)", false),
      learned("no-chain", "ablation", "ablation: without the marker-joint chain (libtorch)", false),
      learned("coupled", "ablation", "ablation: without the decoupled architecture (libtorch)", false),
      MethodKind{"ik-gt", "", true,
                 "Ceres IK, subject calibrated from the ground truth of the window's first --calib-frames frames "
                 "(ARG: template model folder; default models/default)",
                 [](const MethodSpec& s, const MethodSettings& m) {
                   return make_ik(CalibrationOptions::Source::GroundTruth, s, m);
                 },
                 /*needs_ground_truth=*/true},
      MethodKind{"ik-markers", "", true,
                 "Ceres IK, subject calibrated from the input markers of the window's first --calib-frames frames "
                 "(ARG: template model folder; default models/default)",
                 [](const MethodSpec& s, const MethodSettings& m) {
                   return make_ik(CalibrationOptions::Source::Markers, s, m);
                 }},
      MethodKind{"neighbour-fill", "", true,
                 "LocalMoCap / RoMo family: rigid-body + temporal fill of the occluded markers (subject from the "
                 "card's fill options), then a per-frame network (ARG: model folder of arch neighbour-fill)",
                 compare_detail::make_neighbour_fill},
      MethodKind{"hybrid", "", true,
                 "the solver's output as initial guess and occlusion fill of the Ceres IK, subject calibrated from "
                 "the ground truth of the window's first --calib-frames frames (ARG: openmocap model folder; "
                 "default models/default)",
                 compare_detail::make_hybrid, /*needs_ground_truth=*/true},
  };
  return kinds;
}

const MethodKind& find_method_kind(const std::string& name, const std::string& entry) {
  std::string known;
  for (const auto& k : method_kinds()) {
    if (k.name == name) return k;
    known += (known.empty() ? "" : ", ") + k.name;
  }
  throw Error(fmt::format("compare: unknown method '{}' in --solvers entry '{}' (known: {})", name, entry, known));
}

MethodSpec parse_method_spec(const std::string& text) {
  MethodSpec s;
  s.text = text;
  const auto eq = text.find('=');
  s.label = text.substr(0, eq);
  if (eq != std::string::npos) {
    s.arg = text.substr(eq + 1);
    if (s.arg.empty()) throw Error(fmt::format("compare: --solvers entry '{}' has an empty argument after '='", text));
  }
  const auto at = s.label.find('@');
  s.kind = s.label.substr(0, at);
  if (!valid_name(s.kind) || (at != std::string::npos && !valid_name(s.label.substr(at + 1))))
    throw Error(fmt::format("compare: bad --solvers entry '{}' (expected KIND[@TAG][=ARG], names of letters, digits, "
                            "'-', '_', '.', '+')",
                            text));
  find_method_kind(s.kind, text);
  return s;
}

std::vector<MethodSpec> parse_method_specs(const std::vector<std::string>& entries) {
  std::vector<MethodSpec> out;
  std::set<std::string> labels;
  for (const auto& e : entries) {
    out.push_back(parse_method_spec(e));
    if (!labels.insert(out.back().label).second)
      throw Error(fmt::format("compare: method '{}' is given twice in --solvers (tell them apart: {}@TAG=...)",
                              out.back().label, out.back().kind));
  }
  if (out.empty()) throw Error("compare: --solvers is empty");
  return out;
}

std::unique_ptr<CompareMethod> make_method(const MethodSpec& spec, const MethodSettings& settings) {
  return find_method_kind(spec.kind, spec.text).make(spec, settings);
}

}  // namespace omc
