#include "openmocap/take/viewer_page.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/take/exports.hpp"

namespace omc {
namespace {

static_assert(std::endian::native == std::endian::little,
              "the page's float32 arrays are little-endian; add a byte swap for this host");

[[noreturn]] void fail(const ViewerPageOptions& o, const std::string& msg) {
  throw Error::in_file(o.source, msg);
}

const Json& required(const Json& s, const char* key, const ViewerPageOptions& o) {
  if (!s.contains(key)) fail(o, fmt::format("not a complete solve result: missing key '{}'", key));
  return s[key];
}

std::vector<std::string> string_array(const Json& s, const char* key, const ViewerPageOptions& o) {
  const Json& a = required(s, key, o);
  if (!a.is_array()) fail(o, fmt::format("key '{}' must be an array of names", key));
  std::vector<std::string> out;
  out.reserve(a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_string()) fail(o, fmt::format("key '{}': entry {} is not a string", key, i));
    out.push_back(a[i].get<std::string>());
  }
  return out;
}

void put_f32(std::string& bytes, double v) {
  const float f = std::isfinite(v) ? static_cast<float>(v) : std::numeric_limits<float>::quiet_NaN();
  char b[4];
  std::memcpy(b, &f, 4);
  bytes.append(b, 4);
}

/// [F][N][W] numbers into float32 bytes; a null point or coordinate is NaN
/// (the solver writes null for a value it could not compute, the input for a
/// missing marker).
std::string pack_values(const Json& s, const char* key, size_t F, size_t N, size_t W, const ViewerPageOptions& o) {
  const Json& a = required(s, key, o);
  if (!a.is_array() || a.size() != F)
    fail(o, fmt::format("key '{}' must have one entry per frame ({}), has {}", key, F,
                        a.is_array() ? std::to_string(a.size()) : std::string("no array")));
  std::string bytes;
  bytes.reserve(F * N * W * 4);
  for (size_t f = 0; f < F; ++f) {
    const Json& fr = a[f];
    if (!fr.is_array() || fr.size() != N)
      fail(o, fmt::format("key '{}', frame {}: expected {} points, found {}", key, f, N,
                          fr.is_array() ? std::to_string(fr.size()) : std::string(fr.type_name())));
    for (size_t n = 0; n < N; ++n) {
      const Json& p = fr[n];
      if (p.is_null()) {
        for (size_t c = 0; c < W; ++c) put_f32(bytes, NAN);
        continue;
      }
      if (!p.is_array() || p.size() != W)
        fail(o, fmt::format("key '{}', frame {}, point {}: expected {} or null", key, f, n,
                            W == 3 ? "[x, y, z]" : "[w, x, y, z]"));
      for (size_t c = 0; c < W; ++c) {
        if (p[c].is_number())
          put_f32(bytes, p[c].get<double>());
        else if (p[c].is_null())
          put_f32(bytes, NAN);
        else
          fail(o, fmt::format("key '{}', frame {}, point {}: coordinate {} is not a number", key, f, n, c));
      }
    }
  }
  return bytes;
}

std::string pack_points(const Json& s, const char* key, size_t F, size_t N, const ViewerPageOptions& o) {
  return pack_values(s, key, F, N, 3, o);
}

std::array<double, 3> vec3(const Json& v, const std::string& what, const ViewerPageOptions& o) {
  if (!v.is_array() || v.size() != 3) fail(o, what + ": expected [x, y, z]");
  std::array<double, 3> r{};
  for (int c = 0; c < 3; ++c) {
    if (!v[c].is_number() || !std::isfinite(v[c].get<double>())) fail(o, what + ": expected 3 finite numbers");
    r[c] = v[c].get<double>();
  }
  return r;
}

/// Cameras as {name, position, look_at}; the rig JSON's `orientation` (its
/// third column is the viewing direction) and `quaternion` forms are
/// accepted too, so a rig file's cameras can be passed through unchanged.
Json pack_cameras(const Json& cams, const ViewerPageOptions& o) {
  if (!cams.is_array()) fail(o, "key 'cameras' must be an array of {position, look_at}");
  Json out = Json::array();
  for (size_t i = 0; i < cams.size(); ++i) {
    const Json& c = cams[i];
    const std::string where = fmt::format("cameras[{}]", i);
    if (!c.is_object() || !c.contains("position")) fail(o, where + ": missing 'position'");
    const auto p = vec3(c["position"], where + ".position", o);
    std::array<double, 3> dir{};
    if (c.contains("look_at")) {
      const auto t = vec3(c["look_at"], where + ".look_at", o);
      for (int k = 0; k < 3; ++k) dir[k] = t[k] - p[k];
    } else if (c.contains("orientation")) {
      const Json& r = c["orientation"];
      if (!r.is_array() || r.size() != 3) fail(o, where + ".orientation: expected 3 rows of 3 numbers");
      for (int k = 0; k < 3; ++k) dir[k] = vec3(r[k], where + ".orientation", o)[2];
    } else if (c.contains("quaternion")) {
      const Json& q = c["quaternion"];
      if (!q.is_array() || q.size() != 4 || !std::all_of(q.begin(), q.end(), [](const Json& x) { return x.is_number(); }))
        fail(o, where + ".quaternion: expected [w, x, y, z]");
      const double w = q[0], x = q[1], y = q[2], z = q[3];
      dir = {2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)};  // R * (0, 0, 1)
    } else {
      fail(o, where + ": needs 'look_at', 'orientation' or 'quaternion'");
    }
    const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    if (!(len > 1e-9) || !std::isfinite(len)) fail(o, where + ": the viewing direction is zero");
    Json cam;
    cam["name"] = c.contains("name") && c["name"].is_string() ? c["name"].get<std::string>() : fmt::format("cam{}", i + 1);
    cam["position"] = p;
    cam["look_at"] = {p[0] + dir[0] / len, p[1] + dir[1] / len, p[2] + dir[2] / len};
    out.push_back(std::move(cam));
  }
  return out;
}

std::string file_name_of(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

std::string base64_encode(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  auto at = [&](size_t k) { return static_cast<unsigned>(static_cast<unsigned char>(bytes[k])); };
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = at(i) << 16 | at(i + 1) << 8 | at(i + 2);
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += kAlphabet[v >> 6 & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = at(i) << 16;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = at(i) << 16 | at(i + 1) << 8;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += kAlphabet[v >> 6 & 63];
    out += '=';
  }
  return out;
}

std::optional<std::string> base64_decode(std::string_view text) {
  if (text.size() % 4 != 0) return std::nullopt;
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  out.reserve(text.size() / 4 * 3);
  for (size_t i = 0; i < text.size(); i += 4) {
    const bool last = i + 4 == text.size();
    const int pad = last ? (text[i + 3] == '=') + (text[i + 2] == '=' && text[i + 3] == '=') : 0;
    unsigned v = 0;
    for (int k = 0; k < 4; ++k) {
      const int d = k >= 4 - pad ? 0 : value(text[i + k]);
      if (d < 0) return std::nullopt;
      v = v << 6 | static_cast<unsigned>(d);
    }
    out += static_cast<char>(v >> 16 & 0xff);
    if (pad < 2) out += static_cast<char>(v >> 8 & 0xff);
    if (pad < 1) out += static_cast<char>(v & 0xff);
  }
  return out;
}

std::string escape_json_for_script(std::string_view json) {
  std::string out;
  out.reserve(json.size());
  for (char c : json) {
    if (c == '<')
      out += "\\u003c";
    else if (c == '>')
      out += "\\u003e";
    else if (c == '&')
      out += "\\u0026";
    else
      out += c;
  }
  return out;
}

std::string escape_script_text(std::string_view js) {
  std::string out;
  out.reserve(js.size());
  static constexpr std::string_view kTag = "</script";
  for (size_t i = 0; i < js.size(); ++i) {
    if (js[i] == '<' && i + kTag.size() <= js.size()) {
      bool match = true;
      for (size_t k = 1; k < kTag.size() && match; ++k)
        match = std::tolower(static_cast<unsigned char>(js[i + k])) == kTag[k];
      if (match) {
        out += "<\\/";
        ++i;  // skip the '/', the name follows unchanged
        continue;
      }
    }
    out += js[i];
  }
  return out;
}

Json viewer_page_data(const Json& s, const ViewerPageOptions& o) {
  if (!s.is_object()) fail(o, "not an openmocap solve result (expected a JSON object)");
  if (!s.contains("format") || !s["format"].is_string() || s["format"].get<std::string>() != "openmocap-solve")
    fail(o, fmt::format("not an openmocap solve result (format '{}'; expected 'openmocap-solve', "
                        "the JSON written by `openmocap solve`)",
                        s.contains("format") && s["format"].is_string() ? s["format"].get<std::string>() : ""));
  if (!(o.shift_threshold > 0) || !std::isfinite(o.shift_threshold))
    throw Error(fmt::format("the shift threshold must be a positive number of metres (got {})", o.shift_threshold));

  const Json& fps_j = required(s, "fps", o);
  if (!fps_j.is_number() || !(fps_j.get<double>() > 0) || !std::isfinite(fps_j.get<double>()))
    fail(o, "key 'fps' must be a positive number");
  const Json& joints = required(s, "joints", o);
  if (!joints.is_array() || joints.empty()) fail(o, "key 'joints' must be a non-empty array of frames");
  const size_t F = joints.size();
  if (s.contains("frames")) {
    if (!s["frames"].is_number_integer() || s["frames"].get<long long>() != static_cast<long long>(F))
      fail(o, fmt::format("key 'frames' ({}) does not match the {} frames of 'joints'", s["frames"].dump(), F));
  }
  const auto joint_names = string_array(s, "joint_names", o);
  const auto marker_names = string_array(s, "marker_names", o);
  const size_t J = joint_names.size(), K = marker_names.size();
  if (J == 0) fail(o, "key 'joint_names' is empty");

  const Json& parents = required(s, "parents", o);
  if (!parents.is_array() || parents.size() != J)
    fail(o, fmt::format("key 'parents' must have one entry per joint ({})", J));
  std::vector<int> par(J);
  for (size_t j = 0; j < J; ++j) {
    if (!parents[j].is_number_integer()) fail(o, fmt::format("key 'parents': entry {} is not an integer", j));
    const long long p = parents[j].get<long long>();
    if (p < -1 || p >= static_cast<long long>(J) || p == static_cast<long long>(j))
      fail(o, fmt::format("key 'parents': joint {} ({}) has parent {}, expected -1 or another joint index",
                          j, joint_names[j], p));
    par[j] = static_cast<int>(p);
  }

  std::string valid(F, '\1');
  if (s.contains("valid")) {
    const Json& v = s["valid"];
    if (!v.is_array() || v.size() != F) fail(o, fmt::format("key 'valid' must have one entry per frame ({})", F));
    for (size_t f = 0; f < F; ++f) {
      if (v[f].is_boolean())
        valid[f] = v[f].get<bool>() ? '\1' : '\0';
      else if (v[f].is_number())
        valid[f] = v[f].get<double>() != 0 ? '\1' : '\0';
      else
        fail(o, fmt::format("key 'valid', frame {}: expected true or false", f));
    }
  }

  std::string title = o.title;
  const std::string source = s.contains("source") && s["source"].is_string() ? s["source"].get<std::string>() : "";
  if (title.empty()) title = source.empty() ? "OpenMoCap take" : file_name_of(source);

  Json d;
  d["format"] = "openmocap-viewer-data";
  d["version"] = 1;
  d["title"] = title;
  d["source"] = source;
  d["fps"] = fps_j.get<double>();
  d["frames"] = F;
  d["joint_names"] = joint_names;
  d["parents"] = par;
  d["marker_names"] = marker_names;
  d["shift_threshold"] = o.shift_threshold;
  d["valid"] = base64_encode(valid);
  d["joints"] = base64_encode(pack_points(s, "joints", F, J, o));
  d["markers"] = base64_encode(pack_points(s, "markers", F, K, o));
  if (s.contains("input_markers") && !s["input_markers"].is_null())
    d["input_markers"] = base64_encode(pack_points(s, "input_markers", F, K, o));
  d["cameras"] = s.contains("cameras") ? pack_cameras(s["cameras"], o) : Json::array();
  if (s.contains("mesh") && !s["mesh"].is_null()) {
    const BodyMeshData mesh = read_body_mesh_json(s["mesh"], o.source);
    if (mesh.joint_names != joint_names)
      fail(o, "key 'mesh.joint_names' differs from the result's 'joint_names' (a body mesh of another skeleton)");
    d["mesh"] = s["mesh"];
    // World rotations (w, x, y, z) per frame and joint: the mesh's skinning.
    d["rotations"] = base64_encode(pack_values(s, "rotations", F, J, 4, o));
  }
  return d;
}

namespace {
std::string page_html(const Json& data);
}

std::string viewer_page_html(const Json& solution, const ViewerPageOptions& o) {
  // Checked first so a bad file is reported as such even without a bundle.
  return page_html(viewer_page_data(solution, o));
}

std::string viewer_live_page_html(const std::string& url, const ViewerPageOptions& o) {
  const bool scheme = url.rfind("ws://", 0) == 0 || url.rfind("wss://", 0) == 0;
  const std::size_t host = url.find("//") + 2;
  if (!scheme || url.size() <= host || url.find_first_of(" \t\r\n\"<>") != std::string::npos)
    throw Error(fmt::format("view --live: '{}' is not a WebSocket URL (ws://host:port, e.g. ws://127.0.0.1:9764)", url));
  if (!(o.shift_threshold > 0) || !std::isfinite(o.shift_threshold))
    throw Error("view --live: the shift threshold must be a positive number of metres");
  const Json data{{"format", "openmocap-viewer-live"},
                  {"url", url},
                  {"title", o.title.empty() ? "OpenMoCap live (" + url + ")" : o.title},
                  {"shift_threshold", o.shift_threshold}};
  return page_html(data);
}

namespace {
std::string page_html(const Json& data) {
  if (!viewer_bundle_available())
    throw Error("this openmocap was built without the viewer bundle (node and npm were not found at "
                "build time); run scripts/install-deps.sh and rebuild");
  const std::string title = data["title"].get<std::string>();
  std::string html;
  const std::string_view js = viewer_bundle_js();
  html.reserve(js.size() + 4096);
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
          "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
          "<meta name=\"generator\" content=\"openmocap view\">\n<title>";
  html += xml_escape(title);
  html += "</title>\n</head>\n<body>\n<noscript>This page needs JavaScript and WebGL to show the take.</noscript>\n"
          "<script id=\"omc-data\" type=\"application/json\">";
  // nlohmann's dump rejects invalid UTF-8 in names; "replace" keeps the page
  // writable and shows U+FFFD where a label was not UTF-8.
  html += escape_json_for_script(data.dump(-1, ' ', false, Json::error_handler_t::replace));
  html += "</script>\n<script>\n";
  html += escape_script_text(js);
  html += "\n</script>\n</body>\n</html>\n";
  return html;
}
}  // namespace

void write_viewer_page(const std::filesystem::path& path, const Json& solution, const ViewerPageOptions& options) {
  write_file_atomic(path, viewer_page_html(solution, options));
}

}  // namespace omc
