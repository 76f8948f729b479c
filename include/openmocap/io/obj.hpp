#pragma once
// A small Wavefront OBJ reader: `v` (x y z [w], extra colour values are
// ignored), `vt`, `vn`, `f` in the forms i, i/t, i//n and i/t/n (1-based or
// negative = relative to the end), `g` groups. Polygons are fanned into
// triangles (a quad a b c d becomes (a b c) and (a c d)). Other statements
// (o, s, usemtl, mtllib, l, p, ...) are skipped. Malformed lines throw
// omc::Error with the 1-based line number. Indices in ObjMesh are 0-based.
#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "openmocap/core/types.hpp"

namespace omc {

struct ObjTriangle {
  std::array<int, 3> v{-1, -1, -1};   ///< position indices (0-based)
  std::array<int, 3> vt{-1, -1, -1};  ///< texcoord indices, -1 when absent
  std::array<int, 3> vn{-1, -1, -1};  ///< normal indices, -1 when absent
  int group = 0;                      ///< index into ObjMesh::groups
  int face = 0;                       ///< index of the source polygon (0-based)
};

struct ObjMesh {
  std::vector<Vec3> positions;
  std::vector<Eigen::Vector2d> texcoords;
  std::vector<Vec3> normals;
  std::vector<ObjTriangle> triangles;
  /// Distinct group names in order of first use; groups[0] = "default"
  /// (faces before any `g`). A `g` with several names keeps the whole text.
  std::vector<std::string> groups{"default"};
  int face_count = 0;  ///< source polygons (before triangulation)

  /// Index of a group name, or -1.
  int find_group(std::string_view name) const;
  /// Sorted, distinct position indices used by the faces of a group.
  std::vector<int> group_vertices(int group) const;
};

/// Parses OBJ text; `source` names the file in errors.
ObjMesh parse_obj(std::string_view text, const std::string& source = "<memory>");
/// Reads an OBJ file (.obj or .obj.gz).
ObjMesh read_obj(const std::filesystem::path& path);

}  // namespace omc
