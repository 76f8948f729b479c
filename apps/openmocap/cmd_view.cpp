// openmocap view RESULT.json --out take.html: one self-contained HTML page
// (three.js bundle + the take's data) that shows the solved skeleton and the
// markers offline (take/viewer_page.hpp, docs/FORMATS.md "Viewer page").
#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "openmocap/core/assets.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/take/exports.hpp"
#include "openmocap/take/viewer_page.hpp"

namespace omc::cli {

Runner register_view(CLI::App& app) {
  auto* sub = app.add_subcommand("view", "Write a self-contained HTML viewer page (three.js) for a solve result");
  static std::string input, out, title, rig, live, mesh = "auto", makehuman_dir;
  static double shift_threshold = 0.03;
  sub->add_option("result", input, "Solve result: the JSON written by `openmocap solve` / `openmocap demo`");
  sub->add_option("--live", live,
                  "Instead of a result: a live page that shows what `openmocap serve --ws` broadcasts at this "
                  "WebSocket URL (e.g. ws://127.0.0.1:9764)");
  sub->add_option("--out", out, "Output HTML page (default: RESULT with extension .html)");
  sub->add_option("--title", title, "Page title (default: the take's source file name)");
  sub->add_option("--shift-threshold", shift_threshold,
                  "Metres: an input marker farther than this from its reconstruction is shown as shifted (default 0.03)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--rig", rig, "Show the cameras of a rig: a rig JSON file or a preset name (assets/rigs)");
  sub->add_option("--mesh", mesh,
                  "Body mesh: auto (default: the result's own, from `solve --mesh`), none, procedural, makehuman "
                  "(built here, bound to the result's joints)")
      ->check(CLI::IsMember({"auto", "none", "procedural", "makehuman"}));
  sub->add_option("--makehuman", makehuman_dir, "MakeHuman assets folder for --mesh makehuman (default: shared data)");
  return [] {
    namespace fs = std::filesystem;
    // Before any work: a build without the bundle cannot write a page at all.
    if (!viewer_bundle_available())
      throw Error("view: this openmocap was built without the viewer bundle (node and npm were not found "
                  "at build time); run scripts/install-deps.sh and rebuild");
    if (!live.empty()) {
      if (!input.empty()) throw Error("view: give either a RESULT file or --live URL, not both");
      if (!rig.empty()) throw Error("view --live: --rig is not supported for live pages");
      if (mesh != "auto" && mesh != "none") throw Error("view --live: --mesh is not supported for live pages");
      ViewerPageOptions o;
      o.title = title;
      o.shift_threshold = shift_threshold;
      const fs::path page = out.empty() ? fs::path("live.html") : fs::path(out);
      const std::string html = viewer_live_page_html(live, o);
      if (page.has_parent_path()) fs::create_directories(page.parent_path());
      write_file_atomic(page, html);
      std::cout << fmt::format("wrote {} ({:.1f} MB): a live page for {} (start `openmocap serve --ws ...`)\n",
                               page.string(), html.size() / 1e6, live);
      return 0;
    }
    if (input.empty()) throw Error("view: a RESULT file (or --live URL) is required");
    if (fs::path(input).extension() == ".npz")
      throw Error::in_file(input, "view reads the JSON data of `openmocap solve` (--data-out FILE.json), not npz");
    // The body first: missing MakeHuman assets fail before reading a long take.
    const auto body = mesh == "auto" ? nullptr : mesh_body(mesh, makehuman_dir, "view");
    Json solution = load_json(input);
    if (mesh != "auto" && solution.is_object()) {
      if (!body) {
        solution.erase("mesh");
      } else {
        if (!solution.contains("joint_names") || !solution["joint_names"].is_array())
          throw Error::in_file(input, "not a complete solve result: missing key 'joint_names'");
        std::vector<std::string> names;
        for (const Json& n : solution["joint_names"]) {
          if (!n.is_string()) throw Error::in_file(input, "key 'joint_names': an entry is not a string");
          names.push_back(n.get<std::string>());
        }
        solution["mesh"] = body_mesh_json(*body, names, mesh);
      }
    }
    if (!rig.empty()) {
      fs::path rp = rig;
      if (!fs::exists(rp) && rp.extension().empty()) rp = assets_dir() / "rigs" / (rig + ".json");
      if (!fs::exists(rp)) throw Error::in_file(rig, "no such rig file or preset (assets/rigs/*.json)");
      const Json r = load_json(rp);
      if (!r.is_object() || !r.contains("cameras"))
        throw Error::in_file(rp.string(), "not a camera rig: missing key 'cameras'");
      if (solution.is_object()) solution["cameras"] = r["cameras"];
    }
    ViewerPageOptions o;
    o.title = title;
    o.shift_threshold = shift_threshold;
    o.source = input;
    const fs::path page = out.empty() ? fs::path(input).replace_extension(".html") : fs::path(out);
    if (page.has_parent_path()) fs::create_directories(page.parent_path());
    const std::string html = viewer_page_html(solution, o);
    write_file_atomic(page, html);
    std::cout << fmt::format("wrote {} ({:.1f} MB, {} frames at {} Hz{}): open it in a browser, no network needed\n",
                             page.string(), html.size() / 1e6, solution["joints"].size(),
                             solution["fps"].get<double>(),
                             solution.contains("mesh") && solution["mesh"].is_object()
                                 ? fmt::format(", {} body mesh", solution["mesh"].value("kind", std::string("a")))
                                 : "");
    return 0;
  };
}

}  // namespace omc::cli
