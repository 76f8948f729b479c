#pragma once
// The viewer page: one self-contained HTML file (three.js bundle and the
// take's data inlined) that shows a solve result offline, from file://
// (docs/FORMATS.md "Viewer page"). The bundle is built from web/viewer/ by
// esbuild at build time (cmake/Viewer.cmake); a build without node/npm has
// no bundle, and then writing a page is an error that says so.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "openmocap/core/json.hpp"

namespace omc {

struct ViewerPageOptions {
  /// Page title; empty: the solution's "source" file name, else "OpenMoCap take".
  std::string title;
  /// An input marker farther than this (metres) from its reconstruction is
  /// drawn as "shifted" (input and corrected point); adjustable in the page.
  double shift_threshold = 0.03;
  /// Name of the solution file, used in error messages.
  std::string source = "solution";
};

/// False when this build has no viewer bundle (node/npm missing at build time).
bool viewer_bundle_available();
/// The minified IIFE bundle (three.js + web/viewer/src); empty without it.
std::string_view viewer_bundle_js();

/// Checks a solve result (the JSON of `openmocap solve`, format
/// "openmocap-solve") and packs what the viewer reads: names as JSON,
/// per-frame arrays as base64 little-endian float32 (NaN = missing). An
/// optional `mesh` (the body mesh of `solve --mesh`, exports.hpp
/// body_mesh_json) is checked (read_body_mesh_json, joint names equal to the
/// result's) and passed on with the world `rotations` it is skinned with.
/// Throws omc::Error naming options.source and the bad key / frame.
Json viewer_page_data(const Json& solution, const ViewerPageOptions& options = {});

/// The whole page. Throws omc::Error on a bad solution or without a bundle.
std::string viewer_page_html(const Json& solution, const ViewerPageOptions& options = {});

/// A live page (no take data): it connects to `openmocap serve --ws` at
/// `url` (ws:// or wss://) and draws each "result" message as it comes
/// (docs/FORMATS.md "WebSocket messages"). Throws omc::Error on a bad URL
/// or without a bundle.
std::string viewer_live_page_html(const std::string& url, const ViewerPageOptions& options = {});

/// Writes viewer_page_html atomically to `path`.
void write_viewer_page(const std::filesystem::path& path, const Json& solution,
                       const ViewerPageOptions& options = {});

/// JSON text made safe inside <script type="application/json">: every '<',
/// '>' and '&' becomes a \u escape (they only occur inside JSON strings), so
/// "</script>" or "<!--" in a label cannot end or confuse the block.
std::string escape_json_for_script(std::string_view json);
/// Script text made safe inside <script>: "</script" (any case) becomes
/// "<\/script", which means the same in JS strings, regexes and comments.
std::string escape_script_text(std::string_view js);
/// Standard base64 (RFC 4648, with padding).
std::string base64_encode(std::string_view bytes);
/// Its inverse; nullopt for text that is not standard padded base64.
std::optional<std::string> base64_decode(std::string_view text);

}  // namespace omc
