#include "openmocap/io/obj.hpp"

#include <algorithm>
#include <charconv>
#include <unordered_map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"

namespace omc {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view next_token(std::string_view& s) {
  size_t i = 0;
  while (i < s.size() && is_space(s[i])) ++i;
  size_t j = i;
  while (j < s.size() && !is_space(s[j])) ++j;
  auto tok = s.substr(i, j - i);
  s.remove_prefix(j);
  return tok;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

struct Parser {
  const std::string& source;
  ObjMesh mesh;
  int current_group = 0;
  std::unordered_map<std::string, int> group_index{{"default", 0}};
  std::int64_t line = 0;

  [[noreturn]] void fail(const std::string& msg) const { throw Error::at_line(source, line, msg); }

  double number(std::string_view tok, const char* what) const {
    if (tok.empty()) fail(std::string("missing ") + what);
    double v = 0;
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (*b == '+') ++b;
    auto [p, ec] = std::from_chars(b, e, v);
    if (ec != std::errc() || p != e) fail(std::string("bad number '") + std::string(tok) + "' for " + what);
    return v;
  }

  int index(std::string_view tok, int count, const char* what) const {
    long long v = 0;
    const char* b = tok.data();
    const char* e = b + tok.size();
    if (b != e && *b == '+') ++b;
    auto [p, ec] = std::from_chars(b, e, v);
    if (tok.empty() || ec != std::errc() || p != e) fail(std::string("bad ") + what + " index '" + std::string(tok) + "'");
    if (v == 0) fail(std::string(what) + " index 0 (OBJ indices start at 1)");
    long long r = v > 0 ? v - 1 : count + v;
    if (r < 0 || r >= count)
      fail(std::string(what) + " index " + std::to_string(v) + " out of range (" + std::to_string(count) + " defined)");
    return static_cast<int>(r);
  }

  void vertex(std::string_view rest) {
    Vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = number(next_token(rest), "vertex coordinate");
    mesh.positions.push_back(p);
  }
  void texcoord(std::string_view rest) {
    Eigen::Vector2d t(0, 0);
    t[0] = number(next_token(rest), "texture coordinate");
    auto tok = next_token(rest);
    if (!tok.empty()) t[1] = number(tok, "texture coordinate");
    mesh.texcoords.push_back(t);
  }
  void normal(std::string_view rest) {
    Vec3 n;
    for (int k = 0; k < 3; ++k) n[k] = number(next_token(rest), "normal component");
    mesh.normals.push_back(n);
  }
  void face(std::string_view rest) {
    std::array<int, 3> first{}, prev{};
    int n = 0;
    for (auto tok = next_token(rest); !tok.empty(); tok = next_token(rest), ++n) {
      std::array<int, 3> c{-1, -1, -1};
      size_t s1 = tok.find('/');
      c[0] = index(tok.substr(0, s1), static_cast<int>(mesh.positions.size()), "vertex");
      if (s1 != std::string_view::npos) {
        auto r = tok.substr(s1 + 1);
        size_t s2 = r.find('/');
        auto t = r.substr(0, s2);
        if (!t.empty()) c[1] = index(t, static_cast<int>(mesh.texcoords.size()), "texture");
        if (s2 != std::string_view::npos) {
          auto nn = r.substr(s2 + 1);
          if (!nn.empty()) c[2] = index(nn, static_cast<int>(mesh.normals.size()), "normal");
        }
      }
      if (n == 0) first = c;
      if (n >= 2) {
        ObjTriangle tri;
        tri.v = {first[0], prev[0], c[0]};
        tri.vt = {first[1], prev[1], c[1]};
        tri.vn = {first[2], prev[2], c[2]};
        tri.group = current_group;
        tri.face = mesh.face_count;
        mesh.triangles.push_back(tri);
      }
      prev = c;
    }
    if (n < 3) fail("face with " + std::to_string(n) + " vertices (need at least 3)");
    ++mesh.face_count;
  }
  void group(std::string_view rest) {
    std::string name(trim(rest));
    if (name.empty()) name = "default";
    auto [it, inserted] = group_index.emplace(name, static_cast<int>(mesh.groups.size()));
    if (inserted) mesh.groups.push_back(name);
    current_group = it->second;
  }

  void run(std::string_view text) {
    while (!text.empty()) {
      ++line;
      size_t nl = text.find('\n');
      std::string_view l = text.substr(0, nl);
      text.remove_prefix(nl == std::string_view::npos ? text.size() : nl + 1);
      size_t hash = l.find('#');
      if (hash != std::string_view::npos) l = l.substr(0, hash);
      auto key = next_token(l);
      if (key.empty()) continue;
      if (key == "v") vertex(l);
      else if (key == "vt") texcoord(l);
      else if (key == "vn") normal(l);
      else if (key == "f") face(l);
      else if (key == "g") group(l);
      // everything else (o, s, usemtl, mtllib, l, p, vp, ...) is skipped
    }
  }
};

}  // namespace

int ObjMesh::find_group(std::string_view name) const {
  for (size_t i = 0; i < groups.size(); ++i)
    if (groups[i] == name) return static_cast<int>(i);
  return -1;
}

std::vector<int> ObjMesh::group_vertices(int g) const {
  std::vector<int> out;
  for (const auto& t : triangles)
    if (t.group == g) out.insert(out.end(), t.v.begin(), t.v.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

ObjMesh parse_obj(std::string_view text, const std::string& source) {
  Parser p{source, {}};
  p.run(text);
  return std::move(p.mesh);
}

ObjMesh read_obj(const std::filesystem::path& path) {
  return parse_obj(read_file(path), path.string());
}

}  // namespace omc
