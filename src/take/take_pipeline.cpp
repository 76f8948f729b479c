// A real take end to end (take_pipeline.hpp).
#include "openmocap/take/take_pipeline.hpp"

#include <fmt/format.h>

#include <sstream>

#include "openmocap/body/body.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/c3d_writer.hpp"
#include "openmocap/markers/label_map.hpp"

namespace omc {

namespace fs = std::filesystem;

std::set<std::string> parse_take_formats(const std::string& list) {
  static const std::set<std::string> known = {"bvh", "json", "c3d", "gltf", "glb", "qa"};
  std::set<std::string> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto a = item.find_first_not_of(' '), b = item.find_last_not_of(' ');
    if (a == std::string::npos) continue;
    item = item.substr(a, b - a + 1);
    if (!known.count(item))
      throw Error("--formats: unknown format '" + item + "' (expected bvh, json, c3d, gltf, glb, qa)");
    out.insert(item);
  }
  if (out.empty()) throw Error("--formats: no format given (expected bvh, json, c3d, gltf, glb, qa)");
  return out;
}

TakeRunResult run_take(const SolverModel& model, const TakeRunOptions& o) {
  const auto& c = model.config();
  TakeRunResult r;
  LabelMapFile map;
  TakeReadOptions ro = o.read;
  if (!o.label_map.empty()) {
    map = load_label_map(o.label_map);
    ro.label_map = &map;
  }
  r.take = read_take(o.input, c, ro);
  Take& t = r.take;
  const auto& L = t.labels;
  if (!L.missing.empty())
    r.notes.push_back(fmt::format("missing labels (occluded throughout): {}", fmt::join(L.missing, ", ")));
  if (!L.unknown.empty()) r.notes.push_back(fmt::format("unknown labels (ignored): {}", fmt::join(L.unknown, ", ")));
  if (!L.unlabelled.empty())
    r.notes.push_back(fmt::format("unlabelled points (ignored): {}", fmt::join(L.unlabelled, ", ")));
  if (!L.ignored.empty()) r.notes.push_back(fmt::format("ignored by the label map: {}", fmt::join(L.ignored, ", ")));
  for (int k = 0; k < t.markers; ++k)
    if (L.how[k].rfind("alias ", 0) == 0)
      r.notes.push_back(fmt::format("{} taken for {} ({})", L.how[k].substr(6), c.marker_names[k], "built-in alias"));

  r.frame = normalise_take_frame(t, c.marker_names, c.layout, o.frame);
  for (const auto& w : r.frame.warnings) r.notes.push_back(w);
  slice_take(t, o.first, o.frames);

  r.solution = solve_take(model, t, o.batch, o.solve);
  const TakeSolution& s = r.solution;
  if (s.invalid_frames > 0)
    r.notes.push_back(fmt::format("{} frames with no usable marker: the BVH repeats the previous solved frame; flagged "
                                  "in the data", s.invalid_frames));
  const Skeleton sk = solved_skeleton(model, s);
  const Motion motion = solved_motion(sk, s);

  const std::string name = o.name.empty() ? o.input.stem().string() : o.name;
  fs::create_directories(o.out_dir);
  auto out = [&](const std::string& suffix) { return o.out_dir / (name + suffix); };
  Json extra = {{"units", r.frame.units},
                {"file_units", r.frame.file_units},
                {"units_reason", r.frame.units_reason},
                {"scale", r.frame.scale},
                {"extent_m", std::round(r.frame.extent_m * 1e4) / 1e4},
                {"up", r.frame.up},
                {"up_reason", r.frame.up_reason},
                {"first_frame", o.first},
                {"layout", c.layout},
                {"warnings", r.frame.warnings}};
  QaOptions qo = o.qa;
  if (qo.layout.empty()) qo.layout = c.layout;
  r.qa = qa_report(t, s, c.marker_names, c.joint_names, c.parents, qo, extra);

  if (o.formats.count("bvh")) {
    export_bvh(out(".bvh"), sk, motion, o.bvh);
    r.written.push_back(out(".bvh"));
  }
  if (o.formats.count("json")) {
    Json j = solution_json(model, t, s);
    j["labels"]["unknown"] = L.unknown;
    j["labels"]["unlabelled"] = L.unlabelled;
    j["labels"]["ignored"] = L.ignored;
    j["first_frame"] = o.first;
    j["units"] = r.frame.units;
    j["up_axis"] = r.frame.up;
    // The body of --mesh, for the viewer page (docs/FORMATS.md "Viewer page").
    if (o.gltf.body) j["mesh"] = body_mesh_json(*o.gltf.body, c.joint_names, to_string(o.gltf.body->kind));
    save_json(out(".json"), j);
    r.written.push_back(out(".json"));
  }
  if (o.formats.count("c3d")) {
    std::unique_ptr<C3dFile> original;
    if (t.format == "c3d") original = std::make_unique<C3dFile>(read_c3d(o.input));
    const C3dFile f = filled_c3d(original.get(), o.first, t, t.input_labels, c.marker_names, s, r.frame.rotation,
                                 r.frame.scale);
    write_c3d(out("_filled.c3d"), f);
    r.written.push_back(out("_filled.c3d"));
  }
  if (o.formats.count("gltf")) {
    GltfExportOptions g = o.gltf;
    g.binary = false;
    export_gltf(out(".gltf"), sk, motion, g);
    r.written.push_back(out(".gltf"));
  }
  if (o.formats.count("glb")) {
    GltfExportOptions g = o.gltf;
    g.binary = true;
    export_gltf(out(".glb"), sk, motion, g);
    r.written.push_back(out(".glb"));
  }
  if (o.formats.count("qa")) {
    save_json(out("_qa.json"), r.qa);
    write_file_atomic(out("_qa.html"), qa_html(r.qa));
    r.written.push_back(out("_qa.html"));
    r.written.push_back(out("_qa.json"));
  }
  return r;
}

}  // namespace omc
