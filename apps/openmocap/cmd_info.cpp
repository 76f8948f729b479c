// openmocap info FILE [--json OUT]: what a file holds, for every format the
// project reads (motion, marker, body, dataset and asset files).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/npz.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/motion_file.hpp"
#include "openmocap/io/obj.hpp"
#include "openmocap/io/sfu_text.hpp"
#include "openmocap/io/trc.hpp"
#include "openmocap/markers/marker_layout.hpp"

namespace omc::cli {
namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

/// Extension without .gz, lower case (".obj" for "base.obj.gz").
std::string kind_extension(const fs::path& p) {
  fs::path q = p;
  if (lower(q.extension().string()) == ".gz") q = q.stem();
  return lower(q.extension().string());
}

Json describe_markers(const MarkerSequence& seq) {
  Json j;
  j["format"] = seq.source_format;
  j["frames"] = seq.frames;
  j["fps"] = seq.fps;
  j["markers"] = seq.labels;
  j["missing_fraction"] = seq.missing_fraction();
  if (!seq.residual.empty()) {
    size_t filled = 0;
    for (size_t i = 0; i < seq.residual.size(); ++i) filled += seq.visible[i] && seq.residual[i] == 0.0f;
    j["gap_filled_samples"] = filled;  // visible with residual 0
  }
  return j;
}

Json describe_motion(const fs::path& path) {
  MotionFile mf = read_motion(path);
  Json j;
  j["format"] = mf.format;
  j["frames"] = mf.motion.frames;
  j["fps"] = mf.motion.fps;
  j["joints"] = mf.skeleton.names();
  j["original_joint_names"] = mf.original_names;
  j["metres_per_unit"] = mf.scale_m_per_unit;
  if (!mf.scale_reason.empty()) j["scale_reason"] = mf.scale_reason;
  auto rest = mf.skeleton.rest_positions();
  double lo = 0, hi = 0;
  for (auto& p : rest) lo = std::min(lo, p.z()), hi = std::max(hi, p.z());
  j["rest_joint_height_span_m"] = hi - lo;
  if (mf.reference_frames) j["reference_frames"] = mf.reference_frames;
  return j;
}

Json describe_c3d(const fs::path& path) {
  C3dFile c3d = read_c3d(path);
  Json j = describe_markers(to_marker_sequence(c3d));
  j["format"] = "c3d";
  j["point_units"] = c3d.point_units;
  j["storage"] = c3d.float_storage ? "float" : "integer";
  j["processor"] = c3d.processor == C3dProcessor::Intel ? "intel" : c3d.processor == C3dProcessor::DEC ? "dec" : "mips";
  j["analog_channels"] = c3d.analog_channels;
  j["analog_rate"] = c3d.analog_rate;
  j["events"] = c3d.events.size();
  if (!c3d.warnings.empty()) j["warnings"] = c3d.warnings;
  return j;
}

// TRC: the marker summary plus the units the file is written in (positions
// are reported in metres like every marker file).
Json describe_trc(const fs::path& path) {
  Json j = describe_markers(read_trc(path));
  j["format"] = "trc";
  j["marker_count"] = j["markers"].size();
  j["gap_fraction"] = j["missing_fraction"];
  const std::string text = read_file(path);
  const auto lines = split_lines(text);
  auto split_tabs = [](std::string_view l) {
    std::vector<std::string> v;
    std::size_t s = 0;
    for (std::size_t t; (t = l.find('\t', s)) != std::string_view::npos; s = t + 1) v.emplace_back(l.substr(s, t - s));
    v.emplace_back(l.substr(s));
    for (auto& x : v)
      while (!x.empty() && (x.back() == '\r' || x.back() == ' ')) x.pop_back();
    return v;
  };
  if (lines.size() > 2) {
    const auto keys = split_tabs(lines[1]), values = split_tabs(lines[2]);
    for (std::size_t i = 0; i < keys.size() && i < values.size(); ++i)
      if (lower(keys[i]) == "units") j["units"] = values[i];
  }
  return j;
}

Json describe_npz(const fs::path& path) {
  NpzArchive z = read_npz(path);
  Json j;
  j["format"] = "npz";
  Json arrays = Json::object();
  for (const auto& [key, a] : z) arrays[key] = {{"dtype", a.dtype}, {"shape", a.shape}};
  j["arrays"] = arrays;
  // Dataset shards (ours and the official OpenMoCap ones) hold markers in M1.
  if (auto it = z.find("M1"); it != z.end() && it->second.shape.size() == 3) {
    const auto& m1 = it->second;
    j["frames"] = m1.shape[0];
    auto v = m1.to_floats();
    size_t missing = 0;
    if (auto vis = z.find("visible"); vis != z.end()) {
      for (auto x : vis->second.to_ints()) missing += (x == 0);
    } else {
      for (size_t i = 0; i + 2 < v.size(); i += 3) missing += (v[i] == 0 && v[i + 1] == 0 && v[i + 2] == 0);
    }
    j["missing_fraction"] = v.empty() ? 0.0 : static_cast<double>(missing) / (v.size() / 3);
    if (auto names = z.find("marker_names"); names != z.end()) j["markers"] = names->second.to_strings();
    else j["markers"] = m1.shape[1];
  }
  if (auto names = z.find("joint_names"); names != z.end()) j["joints"] = names->second.to_strings();
  if (auto fps = z.find("fps"); fps != z.end() && fps->second.size() == 1) j["fps"] = fps->second.to_doubles().at(0);
  else if (j.contains("frames")) j["fps"] = nullptr;  // not stored (official OpenMoCap files)
  return j;
}

Json describe_obj(const fs::path& path) {
  ObjMesh mesh = read_obj(path);
  return {{"format", "obj"},
          {"vertices", mesh.positions.size()},
          {"triangles", mesh.triangles.size()},
          {"faces", mesh.face_count},
          {"groups", mesh.groups.size()}};
}

Json describe_target(const fs::path& path) {
  // MakeHuman morph target: "index dx dy dz" lines (decimetres), # comments.
  const std::string text = read_file(path);
  auto lines = split_lines(text);
  size_t moved = 0;
  double max_offset = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string line(lines[i]);
    if (line.empty() || line[0] == '#') continue;
    long idx;
    double dx, dy, dz;
    if (std::sscanf(line.c_str(), "%ld %lf %lf %lf", &idx, &dx, &dy, &dz) != 4 || idx < 0 || !std::isfinite(dx + dy + dz))
      throw Error::at_line(path.string(), static_cast<int64_t>(i + 1), "expected 'index dx dy dz'");
    ++moved;
    max_offset = std::max(max_offset, std::sqrt(dx * dx + dy * dy + dz * dz) * 0.1);
  }
  return {{"format", "makehuman-target"}, {"vertices_moved", moved}, {"max_offset_m", max_offset}};
}

Json describe_json(const fs::path& path) {
  Json doc = load_json(path);
  Json j;
  if (doc.is_object() && doc.contains("markers") && doc.contains("reference_markers")) {
    MarkerLayout layout = MarkerLayout::load(path);
    j["format"] = "marker-layout";
    j["markers"] = layout.names();
    return j;
  }
  if (doc.is_object() && doc.contains("cameras")) {
    j["format"] = "camera-rig";
    j["cameras"] = doc["cameras"].size();
    return j;
  }
  if (doc.is_object() && doc.contains("weights") && doc["weights"].is_object()) {
    j["format"] = "skinning-weights";
    std::vector<std::string> joints;
    for (auto& [k, v] : doc["weights"].items()) joints.push_back(k);
    j["joints"] = joints;
    return j;
  }
  if (doc.is_object() && doc.contains("bones") && doc["bones"].is_object()) {
    j["format"] = "makehuman-skeleton";
    std::vector<std::string> joints;
    for (auto& [k, v] : doc["bones"].items()) joints.push_back(k);
    j["joints"] = joints;
    return j;
  }
  // An MPFB2 rig: bone name -> {head, tail, parent, ...}.
  if (doc.is_object() && !doc.empty() && std::all_of(doc.begin(), doc.end(), [](const Json& v) {
        return v.is_object() && v.contains("head") && v.contains("parent");
      })) {
    j["format"] = "mpfb2-rig";
    std::vector<std::string> joints;
    for (auto& [k, v] : doc.items()) joints.push_back(k);
    j["joints"] = joints;
    return j;
  }
  j["format"] = "json";
  if (doc.is_object()) {
    std::vector<std::string> keys;
    for (auto& [k, v] : doc.items()) keys.push_back(k);
    j["keys"] = keys;
  } else if (doc.is_array()) {
    j["entries"] = doc.size();
  }
  return j;
}

Json describe_text(const fs::path& path) {
  const std::string text = read_file(path);
  if (text.find('\0') != std::string::npos)
    throw Error::in_file(path.string(), "unsupported binary file type (expected BVH, ASF, AMC, C3D, TRC, SFU text, "
                                        "OBJ, NPZ, JSON or a MakeHuman target)");
  auto lines = split_lines(text);
  // QTM label list (XML).
  if (text.find("<QTM_Label_List") != std::string::npos) {
    std::vector<std::string> names;
    for (size_t p = text.find("<Name>"); p != std::string::npos; p = text.find("<Name>", p + 1)) {
      size_t e = text.find("</Name>", p);
      if (e == std::string::npos) throw Error::in_file(path.string(), "unterminated <Name> in QTM label list");
      names.push_back(text.substr(p + 6, e - p - 6));
    }
    return {{"format", "qtm-labels"}, {"markers", names}};
  }
  if (!lines.empty() && lines[0].rfind("PathFileType", 0) == 0) return describe_trc(path);
  for (size_t i = 0; i < std::min<size_t>(lines.size(), 5); ++i)
    if (lines[i].rfind("Frames\t", 0) == 0) return describe_markers(read_sfu_text(path));
  Json j;
  if (kind_extension(path) == ".tsv" && !lines.empty()) {
    std::vector<std::string> cols;
    std::string head(lines[0]);
    size_t s = 0;
    for (size_t t; (t = head.find('\t', s)) != std::string::npos; s = t + 1) cols.push_back(head.substr(s, t - s));
    cols.push_back(head.substr(s));
    j["format"] = "tsv";
    j["columns"] = cols;
    j["rows"] = lines.size() - 1;
    return j;
  }
  j["format"] = "text";
  j["lines"] = lines.size();
  return j;
}

Json describe(const fs::path& path) {
  if (!fs::exists(path)) throw Error::in_file(path.string(), "file not found");
  const std::string ext = kind_extension(path);
  if (ext == ".bvh" || ext == ".amc" || ext == ".asf") return describe_motion(path);
  if (ext == ".c3d") return describe_c3d(path);
  if (ext == ".trc") return describe_trc(path);
  if (ext == ".npz") return describe_npz(path);
  if (ext == ".obj") return describe_obj(path);
  if (ext == ".target") return describe_target(path);
  if (ext == ".json" || ext == ".mhskel" || ext == ".mhw") return describe_json(path);
  return describe_text(path);
}

void print_summary(const fs::path& path, const Json& j) {
  fmt::print("{}: {}\n", path.string(), j.value("format", "?"));
  for (auto& [k, v] : j.items()) {
    if (k == "format") continue;
    if (v.is_array() && v.size() > 12) {
      std::vector<std::string> head;
      for (size_t i = 0; i < 8; ++i) head.push_back(v[i].is_string() ? v[i].get<std::string>() : v[i].dump());
      fmt::print("  {:<24} {} ... ({} in all)\n", k, fmt::join(head, " "), v.size());
    } else if (v.is_array() && std::all_of(v.begin(), v.end(), [](const Json& x) { return x.is_string(); })) {
      std::vector<std::string> all;
      for (auto& x : v) all.push_back(x.get<std::string>());
      fmt::print("  {:<24} {}\n", k, fmt::join(all, " "));
    } else {
      fmt::print("  {:<24} {}\n", k, v.dump());
    }
  }
}

}  // namespace

Runner register_info(CLI::App& app) {
  auto* sub = app.add_subcommand("info", "Describe a motion, marker, body, dataset or asset file");
  static std::string file, json_out;
  sub->add_option("FILE", file, "BVH, ASF, AMC, C3D, SFU text, NPZ, OBJ, JSON, MakeHuman target ...")->required();
  sub->add_option("--json", json_out, "Also write the description as JSON to this file ('-' for stdout)");
  return [] {
    Json j = describe(file);
    j["file"] = file;
    if (json_out == "-") {
      std::cout << j.dump(2) << "\n";
    } else {
      print_summary(file, j);
      if (!json_out.empty()) save_json(json_out, j);
    }
    return 0;
  };
}

}  // namespace omc::cli
