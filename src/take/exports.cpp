// Exports of a solved take: BVH, glTF 2.0, filled C3D (exports.hpp).
// This is the one translation unit with the tinygltf implementation (Debian
// libtinygltf-dev is header-only; no stb: we write no images).
// nlohmann/json comes first: the tinygltf implementation includes it inside
// `#pragma GCC visibility push(hidden)`, and a first include there would give
// Json hidden visibility in this unit only (-Wattributes on ModelCard, whose
// Json fields come in through exports.hpp). Its include guard keeps it default.
#include <nlohmann/json.hpp>

#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_USE_CPP14
#include <tiny_gltf.h>

#include "openmocap/take/exports.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <optional>
#include <sstream>

#include "openmocap/body/body.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/io/c3d_writer.hpp"
#include "openmocap/take/viewer_page.hpp"

namespace omc {

namespace fs = std::filesystem;

namespace {
double units_per_metre(const std::string& u) {
  const std::optional<double> metres = parse_length_unit(u);
  if (!metres) throw Error("BVH units must be cm, m, mm, dm or in (got '" + u + "')");
  return 1.0 / *metres;
}
bool y_up(const std::string& up) {
  if (up == "y") return true;
  if (up == "z") return false;
  throw Error("BVH up axis must be y or z (got '" + up + "')");
}

/// Appends an accessor (offset 0 in its view); returns its index.
int add_accessor(tinygltf::Model& model, int view_index, int component, int type, size_t count,
                 std::vector<double> mn, std::vector<double> mx) {
  tinygltf::Accessor a;
  a.bufferView = view_index;
  a.byteOffset = 0;
  a.componentType = component;
  a.count = count;
  a.type = type;
  a.minValues = std::move(mn);
  a.maxValues = std::move(mx);
  model.accessors.push_back(a);
  return static_cast<int>(model.accessors.size() - 1);
}

/// Appends the skinned body (mesh, skin, node) to a model whose nodes 0..J-1
/// are the skeleton's joints and whose buffer 0 exists (see exports.hpp).
void add_body_mesh(tinygltf::Model& model, const Skeleton& sk, const BodyInstance& body, const Mat3& C,
                   const fs::path& path) {
  const int J = sk.size(), V = body.vertex_count(), T = body.triangle_count();
  std::vector<std::string> names(J);
  for (int j = 0; j < J; ++j) names[j] = sk.name(j);
  const BodySkinBinding binding = bind_body_to_skeleton(names, body, path.string() + ": glTF");
  const std::vector<int>& rig_of = binding.rig_of;
  auto& buf = model.buffers[0].data;
  auto put = [&](const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    buf.insert(buf.end(), c, c + n);
  };
  auto align4 = [&] { buf.resize((buf.size() + 3) / 4 * 4, 0); };
  auto view = [&](size_t offset, int target_kind) {
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = offset;
    v.byteLength = buf.size() - offset;
    v.target = target_kind;
    model.bufferViews.push_back(v);
    return static_cast<int>(model.bufferViews.size() - 1);
  };
  auto accessor = [&](int view_index, int component, int type, size_t count, std::vector<double> mn = {},
                      std::vector<double> mx = {}) {
    return add_accessor(model, view_index, component, type, count, std::move(mn), std::move(mx));
  };
  const Eigen::Matrix3f Cf = C.cast<float>();
  align4();
  size_t at = buf.size();
  std::vector<double> pmin(3, INFINITY), pmax(3, -INFINITY);
  for (const Vec3f& v : body.rest_vertices) {
    const Vec3f p = Cf * v;
    if (!p.allFinite()) throw Error::in_file(path.string(), "glTF: the body has a non-finite vertex");
    put(p.data(), 12);
    for (int a = 0; a < 3; ++a) pmin[a] = std::min<double>(pmin[a], p[a]), pmax[a] = std::max<double>(pmax[a], p[a]);
  }
  const int positions = accessor(view(at, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                 TINYGLTF_TYPE_VEC3, V, pmin, pmax);
  at = buf.size();
  for (const Vec3f& n : body.rest_normals) {
    Vec3f q = Cf * n;
    q = q.norm() > 0 ? Vec3f(q.normalized()) : Vec3f(0, 1, 0);
    put(q.data(), 12);
  }
  const int normals =
      accessor(view(at, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, V);
  const bool wide = J > 256;
  const auto& vj = binding.joints;
  const auto& vw = binding.weights;
  at = buf.size();
  for (int i = 0; i < V; ++i)
    for (int k = 0; k < 4; ++k) {
      if (wide) {
        put(&vj[i][k], 2);
      } else {
        const auto b = static_cast<std::uint8_t>(vj[i][k]);
        put(&b, 1);
      }
    }
  const int joints = accessor(view(at, TINYGLTF_TARGET_ARRAY_BUFFER),
                              wide ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                              TINYGLTF_TYPE_VEC4, V);
  at = buf.size();
  for (int i = 0; i < V; ++i) put(vw[i].data(), 16);
  const int weights =
      accessor(view(at, TINYGLTF_TARGET_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC4, V);
  at = buf.size();
  for (const auto& t : body.triangles)
    for (int c : t) {
      if (c < 0 || c >= V) throw Error::in_file(path.string(), "glTF: the body has a triangle index out of range");
      const auto u = static_cast<std::uint32_t>(c);
      put(&u, 4);
    }
  const int indices = accessor(view(at, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                               TINYGLTF_TYPE_SCALAR, static_cast<size_t>(T) * 3);
  at = buf.size();
  for (int j = 0; j < J; ++j) {
    float m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // column-major
    if (rig_of[j] >= 0) {
      const Vec3 r = C * body.rest_joints[rig_of[j]];
      m[12] = static_cast<float>(-r.x()), m[13] = static_cast<float>(-r.y()), m[14] = static_cast<float>(-r.z());
    }
    put(m, 64);
  }
  tinygltf::BufferView ibm_view;
  ibm_view.buffer = 0;
  ibm_view.byteOffset = at;
  ibm_view.byteLength = buf.size() - at;
  model.bufferViews.push_back(ibm_view);
  const int ibm = accessor(static_cast<int>(model.bufferViews.size() - 1), TINYGLTF_COMPONENT_TYPE_FLOAT,
                           TINYGLTF_TYPE_MAT4, J);
  model.buffers[0].data.shrink_to_fit();

  tinygltf::Primitive prim;
  prim.attributes = {{"POSITION", positions}, {"NORMAL", normals}, {"JOINTS_0", joints}, {"WEIGHTS_0", weights}};
  prim.indices = indices;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  tinygltf::Mesh mesh;
  mesh.name = "body";
  mesh.primitives.push_back(prim);
  model.meshes.push_back(mesh);
  tinygltf::Skin skin;
  skin.name = "body";
  skin.inverseBindMatrices = ibm;
  skin.skeleton = 0;
  for (int j = 0; j < J; ++j) skin.joints.push_back(j);
  model.skins.push_back(skin);
  tinygltf::Node node;
  node.name = "body";
  node.mesh = static_cast<int>(model.meshes.size() - 1);
  node.skin = static_cast<int>(model.skins.size() - 1);
  model.nodes.push_back(node);
  model.scenes[0].nodes.push_back(static_cast<int>(model.nodes.size() - 1));
}
}  // namespace

BodySkinBinding bind_body_to_skeleton(const std::vector<std::string>& joint_names, const BodyInstance& body,
                                      const std::string& where) {
  const int J = static_cast<int>(joint_names.size()), B = body.joint_count(), V = body.vertex_count();
  if (V == 0 || body.triangle_count() == 0) throw Error(where + ": the body has no mesh");
  if (J == 0) throw Error(where + ": no skeleton joints to bind the body to");
  if (J > 65536) throw Error(where + ": too many skeleton joints for the skin");
  if (static_cast<int>(body.rest_joints.size()) != B || static_cast<int>(body.weights.size()) != V ||
      static_cast<int>(body.rest_normals.size()) != V)
    throw Error(where + ": the body's rig, weights and mesh differ in size");
  std::map<std::string, int> index;
  for (int j = J - 1; j >= 0; --j) index[joint_names[j]] = j;  // the first of a repeated name
  // Rig joint -> skeleton joint: same name, else the nearest bound ancestor, else the root.
  std::vector<int> bound(B, -1), target(B, 0);
  for (int b = 0; b < B; ++b)
    if (auto it = index.find(body.skeleton.name(b)); it != index.end()) bound[b] = it->second;
  for (int b = 0; b < B; ++b) {
    int a = b;
    while (a >= 0 && bound[a] < 0) a = body.skeleton.parent(a);
    target[b] = a >= 0 ? bound[a] : 0;
  }
  BodySkinBinding r;
  // Bind of skeleton joint j: the rest position of the rig joint bound to it.
  r.rig_of.assign(J, -1);
  for (int b = 0; b < B; ++b)
    if (bound[b] >= 0 && r.rig_of[bound[b]] < 0) r.rig_of[bound[b]] = b;
  for (int b = 0; b < B; ++b)  // unbound rig joints take their target's bind
    if (r.rig_of[target[b]] < 0) r.rig_of[target[b]] = b;
  // Influences remapped to skeleton joints (merged when two rig joints share
  // one), top 4 by weight, renormalised.
  r.joints.resize(V);
  r.weights.resize(V);
  for (int i = 0; i < V; ++i) {
    std::map<int, float> acc;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      const float w = body.weights.weights[i][k];
      if (w > 0) acc[target[body.weights.joints[i][k]]] += w;
    }
    std::vector<std::pair<float, int>> top;
    for (auto [j, w] : acc) top.push_back({w, j});
    std::sort(top.begin(), top.end(),
              [](auto a, auto b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
    if (top.size() > 4) top.resize(4);
    float sum = 0;
    for (auto& t : top) sum += t.first;
    if (!(sum > 0))
      top = {{1.f, target[body.vertex_dominant_joint.empty() ? 0 : body.vertex_dominant_joint[i]]}}, sum = 1;
    r.joints[i] = {0, 0, 0, 0};
    r.weights[i] = {0, 0, 0, 0};
    for (size_t k = 0; k < top.size(); ++k)
      r.joints[i][k] = static_cast<std::uint16_t>(top[k].second), r.weights[i][k] = top[k].first / sum;
  }
  return r;
}

namespace {
template <typename T>
void append_raw(std::string& out, const T& value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  out.append(b, sizeof(T));
}

/// The bytes of a base64 key of `mesh`, checked to hold exactly `count` values of `width` bytes.
std::string mesh_bytes(const Json& m, const char* key, size_t count, size_t width, const std::string& source) {
  if (!m.contains(key) || !m[key].is_string())
    throw Error::in_file(source, fmt::format("key 'mesh.{}' must be a base64 string", key));
  const auto bytes = base64_decode(m[key].get<std::string>());
  if (!bytes) throw Error::in_file(source, fmt::format("key 'mesh.{}' is not valid base64", key));
  if (bytes->size() != count * width)
    throw Error::in_file(source, fmt::format("key 'mesh.{}' holds {} bytes, expected {} ({} x {})", key,
                                             bytes->size(), count * width, count, width));
  return *bytes;
}

size_t mesh_count(const Json& m, const char* key, const std::string& source) {
  if (!m.contains(key) || !m[key].is_number_integer() || m[key].get<long long>() <= 0)
    throw Error::in_file(source, fmt::format("key 'mesh.{}' must be a positive integer", key));
  return static_cast<size_t>(m[key].get<long long>());
}
}  // namespace

std::shared_ptr<const BodyInstance> mesh_body(const std::string& kind, const fs::path& makehuman_dir,
                                              const std::string& who) {
  if (kind == "none") return nullptr;
  if (kind != "procedural" && kind != "makehuman")
    throw Error(who + " --mesh: expected none, procedural or makehuman (got '" + kind + "')");
  BodyOptions bo;
  bo.makehuman_dir = makehuman_dir.empty() ? default_makehuman_dir() : makehuman_dir;
  if (kind == "makehuman" && !makehuman_available(bo.makehuman_dir))
    throw Error::in_file(bo.makehuman_dir.string(),
                         who + " --mesh makehuman: MakeHuman assets not found in this folder (pass --makehuman DIR)");
  return make_body(kind == "makehuman" ? BodyKind::MakeHuman : BodyKind::Procedural, bo)->build();
}

Json body_mesh_json(const BodyInstance& body, const std::vector<std::string>& joint_names, const std::string& kind) {
  const BodySkinBinding b = bind_body_to_skeleton(joint_names, body, "mesh");
  const int V = body.vertex_count(), T = body.triangle_count();
  std::string pos, tri, sj, sw;
  pos.reserve(static_cast<size_t>(V) * 12);
  for (const Vec3f& v : body.rest_vertices) {
    if (!v.allFinite()) throw Error("mesh: the body has a non-finite vertex");
    for (int a = 0; a < 3; ++a) append_raw(pos, v[a]);
  }
  tri.reserve(static_cast<size_t>(T) * 12);
  for (const auto& t : body.triangles)
    for (int c : t) {
      if (c < 0 || c >= V) throw Error("mesh: the body has a triangle index out of range");
      append_raw(tri, static_cast<std::uint32_t>(c));
    }
  for (int i = 0; i < V; ++i)
    for (int k = 0; k < 4; ++k) append_raw(sj, b.joints[i][k]), append_raw(sw, b.weights[i][k]);
  Json bind = Json::array();
  for (int r : b.rig_of) {
    if (r < 0) {
      bind.push_back(nullptr);
      continue;
    }
    const Vec3& p = body.rest_joints[r];
    bind.push_back({std::round(p.x() * 1e6) / 1e6, std::round(p.y() * 1e6) / 1e6, std::round(p.z() * 1e6) / 1e6});
  }
  return Json{{"format", "openmocap-body-mesh"},
              {"version", 1},
              {"kind", kind},
              {"joint_names", joint_names},
              {"vertices", V},
              {"triangles", T},
              {"positions", base64_encode(pos)},
              {"indices", base64_encode(tri)},
              {"skin_joints", base64_encode(sj)},
              {"skin_weights", base64_encode(sw)},
              {"bind", bind}};
}

BodyMeshData read_body_mesh_json(const Json& m, const std::string& source) {
  auto fail = [&](const std::string& msg) { throw Error::in_file(source, msg); };
  if (!m.is_object()) fail("key 'mesh' must be an object (the body mesh of `solve --mesh`)");
  if (!m.contains("format") || m["format"] != "openmocap-body-mesh")
    fail("key 'mesh.format' must be 'openmocap-body-mesh'");
  BodyMeshData d;
  d.kind = m.contains("kind") && m["kind"].is_string() ? m["kind"].get<std::string>() : "";
  if (!m.contains("joint_names") || !m["joint_names"].is_array() || m["joint_names"].empty())
    fail("key 'mesh.joint_names' must be a non-empty array of names");
  for (const Json& n : m["joint_names"]) {
    if (!n.is_string()) fail("key 'mesh.joint_names': an entry is not a string");
    d.joint_names.push_back(n.get<std::string>());
  }
  const size_t J = d.joint_names.size();
  const size_t V = mesh_count(m, "vertices", source), T = mesh_count(m, "triangles", source);
  const std::string pos = mesh_bytes(m, "positions", V * 3, 4, source);
  const std::string tri = mesh_bytes(m, "indices", T * 3, 4, source);
  const std::string sj = mesh_bytes(m, "skin_joints", V * 4, 2, source);
  const std::string sw = mesh_bytes(m, "skin_weights", V * 4, 4, source);
  d.vertices.resize(V);
  for (size_t i = 0; i < V; ++i) {
    std::memcpy(d.vertices[i].data(), pos.data() + i * 12, 12);
    if (!d.vertices[i].allFinite()) fail(fmt::format("key 'mesh.positions': vertex {} is not finite", i));
  }
  d.triangles.resize(T);
  for (size_t t = 0; t < T; ++t) {
    std::memcpy(d.triangles[t].data(), tri.data() + t * 12, 12);
    for (std::uint32_t c : d.triangles[t])
      if (c >= V) fail(fmt::format("key 'mesh.indices': triangle {} has vertex {} (of {})", t, c, V));
  }
  d.joints.resize(V);
  d.weights.resize(V);
  for (size_t i = 0; i < V; ++i) {
    std::memcpy(d.joints[i].data(), sj.data() + i * 8, 8);
    std::memcpy(d.weights[i].data(), sw.data() + i * 16, 16);
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      const float w = d.weights[i][k];
      if (!std::isfinite(w) || w < 0) fail(fmt::format("key 'mesh.skin_weights': vertex {} has weight {}", i, w));
      if (d.joints[i][k] >= J)
        fail(fmt::format("key 'mesh.skin_joints': vertex {} has joint {} (of {})", i, d.joints[i][k], J));
      sum += w;
    }
    if (std::abs(sum - 1.0) > 1e-3)
      fail(fmt::format("key 'mesh.skin_weights': the weights of vertex {} sum to {}, not 1", i, sum));
  }
  if (!m.contains("bind") || !m["bind"].is_array() || m["bind"].size() != J)
    fail(fmt::format("key 'mesh.bind' must have one entry per joint ({})", J));
  d.bind.resize(J);
  for (size_t j = 0; j < J; ++j) {
    const Json& b = m["bind"][j];
    if (b.is_null()) {
      d.bind[j] = Vec3::Constant(NAN);
      continue;
    }
    if (!b.is_array() || b.size() != 3 ||
        !std::all_of(b.begin(), b.end(), [](const Json& x) { return x.is_number() && std::isfinite(x.get<double>()); }))
      fail(fmt::format("key 'mesh.bind', joint {}: expected [x, y, z] or null", j));
    d.bind[j] = Vec3(b[0].get<double>(), b[1].get<double>(), b[2].get<double>());
  }
  for (size_t i = 0; i < V; ++i)
    for (int k = 0; k < 4; ++k)
      if (d.weights[i][k] > 0 && !d.bind[d.joints[i][k]].allFinite())
        fail(fmt::format("key 'mesh.bind': joint {} carries weight (vertex {}) but has no bind position",
                         d.joints[i][k], i));
  return d;
}

std::vector<Vec3f> skin_body_mesh(const BodyMeshData& mesh, const std::vector<Vec3>& positions,
                                  const std::vector<Quat>& rotations) {
  const size_t J = mesh.bind.size();
  if (positions.size() != J || rotations.size() != J) throw Error("skin_body_mesh: one transform per joint needed");
  std::vector<Vec3f> out(mesh.vertices.size());
  for (size_t i = 0; i < out.size(); ++i) {
    Vec3 x = Vec3::Zero();
    for (int k = 0; k < 4; ++k) {
      const float w = mesh.weights[i][k];
      if (!(w > 0)) continue;
      const int j = mesh.joints[i][k];
      x += w * (rotations[j] * (mesh.vertices[i].cast<double>() - mesh.bind[j]) + positions[j]);
    }
    out[i] = x.cast<float>();
  }
  return out;
}

BvhWriteOptions bvh_write_options(const BvhExportOptions& o) {
  BvhWriteOptions w;
  w.units_per_metre = units_per_metre(o.units);
  w.y_up = y_up(o.up);
  return w;
}

BvhReadOptions bvh_read_options(const BvhExportOptions& o) {
  BvhReadOptions r;
  r.scale = 1.0 / units_per_metre(o.units);
  r.y_up = y_up(o.up);
  return r;
}

void export_bvh(const fs::path& path, const Skeleton& sk, const Motion& m, const BvhExportOptions& o) {
  write_bvh(path, sk, m, bvh_write_options(o));
}

void export_gltf(const fs::path& path, const Skeleton& sk, const Motion& m, const GltfExportOptions& o) {
  const int J = sk.size(), F = m.frames;
  if (J == 0 || F == 0) throw Error::in_file(path.string(), "glTF: nothing to write (no joints or no frames)");
  if (m.joints != J) throw Error::in_file(path.string(), "glTF: motion and skeleton differ in joint count");
  // glTF is Y up: p' = C p with C the -90 degree rotation about X (Z up -> Y up:
  // (x, y, z) -> (x, z, -y)); local rotations are conjugated, q' = c q c*.
  Mat3 C;
  C << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const Quat c(C);
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "openmocap solve";
  // One buffer: times (F floats), root translations (F vec3), then J * F quaternions.
  std::vector<unsigned char> buf;
  auto put = [&](float v) {
    unsigned char b[4];
    std::memcpy(b, &v, 4);
    buf.insert(buf.end(), b, b + 4);
  };
  for (int f = 0; f < F; ++f) put(static_cast<float>(f / m.fps));
  const size_t times_bytes = buf.size();
  std::vector<double> tmin(3, INFINITY), tmax(3, -INFINITY);
  for (int f = 0; f < F; ++f) {
    const Vec3 p = C * m.root_positions[f];
    for (int a = 0; a < 3; ++a) {
      put(static_cast<float>(p[a]));
      tmin[a] = std::min(tmin[a], static_cast<double>(static_cast<float>(p[a])));
      tmax[a] = std::max(tmax[a], static_cast<double>(static_cast<float>(p[a])));
    }
  }
  const size_t rot0 = buf.size();
  for (int j = 0; j < J; ++j) {
    Quat prev = Quat::Identity();
    for (int f = 0; f < F; ++f) {
      Quat q = (c * m.rotation(f, j) * c.conjugate()).normalized();
      if (f > 0 && prev.dot(q) < 0) q.coeffs() *= -1;
      prev = q;
      put(static_cast<float>(q.x()));
      put(static_cast<float>(q.y()));
      put(static_cast<float>(q.z()));
      put(static_cast<float>(q.w()));
    }
  }
  tinygltf::Buffer buffer;
  buffer.data = std::move(buf);
  model.buffers.push_back(std::move(buffer));
  auto view = [&](size_t offset, size_t length) {
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = offset;
    v.byteLength = length;
    model.bufferViews.push_back(v);
    return static_cast<int>(model.bufferViews.size() - 1);
  };
  auto accessor = [&](int view_index, int type, size_t count, std::vector<double> mn = {}, std::vector<double> mx = {}) {
    return add_accessor(model, view_index, TINYGLTF_COMPONENT_TYPE_FLOAT, type, count, std::move(mn), std::move(mx));
  };
  const int times = accessor(view(0, times_bytes), TINYGLTF_TYPE_SCALAR, F, {0.0}, {static_cast<float>((F - 1) / m.fps)});
  const int trans = accessor(view(times_bytes, static_cast<size_t>(F) * 12), TINYGLTF_TYPE_VEC3, F, tmin, tmax);
  // Nodes: one per joint, the rest offsets as translations.
  for (int j = 0; j < J; ++j) {
    tinygltf::Node n;
    n.name = sk.name(j);
    const Vec3 off = C * (sk.parent(j) < 0 ? m.root_positions[0] : sk.offset(j));
    n.translation = {off.x(), off.y(), off.z()};
    const Quat q0 = (c * m.rotation(0, j) * c.conjugate()).normalized();
    n.rotation = {q0.x(), q0.y(), q0.z(), q0.w()};
    for (int ch : sk.children(j)) n.children.push_back(ch);
    model.nodes.push_back(n);
  }
  tinygltf::Scene scene;
  scene.name = "take";
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  tinygltf::Animation anim;
  anim.name = "take";
  // One linear sampler over `times` and its channel per animated property.
  auto add_channel = [&](int output, int node, const char* property) {
    tinygltf::AnimationSampler s;
    s.input = times;
    s.output = output;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim.samplers.size() - 1);
    ch.target_node = node;
    ch.target_path = property;
    anim.channels.push_back(ch);
  };
  add_channel(trans, 0, "translation");
  for (int j = 0; j < J; ++j)
    add_channel(accessor(view(rot0 + static_cast<size_t>(j) * F * 16, static_cast<size_t>(F) * 16), TINYGLTF_TYPE_VEC4, F),
                j, "rotation");
  model.animations.push_back(anim);
  if (o.body) add_body_mesh(model, sk, *o.body, C, path);
  tinygltf::TinyGLTF gltf;
  std::ostringstream out;
  if (!gltf.WriteGltfSceneToStream(&model, out, /*prettyPrint=*/!o.binary, /*writeBinary=*/o.binary))
    throw Error::in_file(path.string(), "glTF: tinygltf could not serialise the model");
  write_file_atomic(path, out.str());
}

std::vector<std::uint8_t> filled_mask(const Take& t, const TakeSolution& s) {
  std::vector<std::uint8_t> m(t.visible.size(), 0);
  for (int f = 0; f < t.frames; ++f) {
    if (!s.valid[f]) continue;
    for (int k = 0; k < t.markers; ++k) {
      const size_t i = static_cast<size_t>(f) * t.markers + k;
      m[i] = t.visible[i] ? 0 : 1;
    }
  }
  return m;
}

namespace {
C3dFile cut_c3d(const C3dFile& in, int first, int n) {
  if (first == 0 && n == in.frames) return in;
  C3dFile f = in;
  const size_t P = static_cast<size_t>(in.point_count);
  auto cut = [&](auto& v, size_t per) {
    if (v.size() < (static_cast<size_t>(first) + n) * per) return;
    using V = std::decay_t<decltype(v)>;
    V s(v.begin() + static_cast<std::ptrdiff_t>(first * per), v.begin() + static_cast<std::ptrdiff_t>((first + n) * per));
    v.swap(s);
  };
  cut(f.points, P);
  cut(f.residuals, P);
  cut(f.camera_masks, P);
  cut(f.analogs, static_cast<size_t>(in.analog_channels) * in.analog_samples_per_frame);
  f.frames = n;
  f.frames_claimed = n;
  f.first_frame = in.first_frame + first;
  f.last_frame = f.first_frame + n - 1;
  return f;
}
}  // namespace

C3dFile filled_c3d(const C3dFile* original, int first, const Take& t, const std::vector<std::string>& take_labels,
                   const std::vector<std::string>& names, const TakeSolution& s, const Mat3& rotation,
                   double scale) {
  const int K = t.markers, F = t.frames;
  if (s.frames != F || s.markers != K) throw Error("filled_c3d: solution and take differ in size");
  const auto filled_all = filled_mask(t, s);
  MarkerSequence seq;
  seq.fps = t.fps;
  seq.frames = F;
  seq.source_format = "c3d";
  std::vector<int> cols;  // model markers written
  for (int k = 0; k < K; ++k) {
    if (original) {
      const int i = t.labels.input_of_model[k];
      if (i < 0) continue;  // no point of the original carries it
      seq.labels.push_back(take_labels.at(static_cast<size_t>(i)));
    } else {
      seq.labels.push_back(names[k]);
    }
    cols.push_back(k);
  }
  const size_t N = cols.size();
  seq.positions.assign(static_cast<size_t>(F) * N, Vec3f::Zero());
  seq.visible.assign(static_cast<size_t>(F) * N, 0);
  std::vector<std::uint8_t> filled(static_cast<size_t>(F) * N, 0);
  for (int f = 0; f < F; ++f)
    for (size_t c = 0; c < N; ++c) {
      const size_t src = static_cast<size_t>(f) * K + cols[c], dst = static_cast<size_t>(f) * N + c;
      if (t.visible[src]) {
        seq.positions[dst] = t.positions[src];
        seq.visible[dst] = 1;
      } else if (filled_all[src]) {
        seq.positions[dst] = s.marker_positions[src].cast<float>();
        filled[dst] = 1;
      }
    }
  if (original) {
    const Eigen::Matrix3f back = (rotation.transpose() / scale).cast<float>();
    for (size_t i = 0; i < seq.positions.size(); ++i)
      if (seq.visible[i] || filled[i]) seq.positions[i] = back * seq.positions[i];
    const C3dFile cut = cut_c3d(*original, first, F);
    return c3d_with_markers(&cut, seq, filled);
  }
  return c3d_with_markers(nullptr, seq, filled);
}

}  // namespace omc
