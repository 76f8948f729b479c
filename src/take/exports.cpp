// Exports of a solved take: BVH, glTF 2.0, filled C3D (exports.hpp).
// This is the one translation unit with the tinygltf implementation (Debian
// libtinygltf-dev is header-only; no stb: we write no images).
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
#include <cstring>
#include <map>
#include <sstream>

#include "openmocap/body/body.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/c3d_writer.hpp"

namespace omc {

namespace fs = std::filesystem;

namespace {
double units_per_metre(const std::string& u) {
  if (u == "cm") return 100.0;
  if (u == "m") return 1.0;
  if (u == "mm") return 1000.0;
  if (u == "in") return 1.0 / 0.0254;
  throw Error("BVH units must be cm, m, mm or in (got '" + u + "')");
}
bool y_up(const std::string& up) {
  if (up == "y") return true;
  if (up == "z") return false;
  throw Error("BVH up axis must be y or z (got '" + up + "')");
}

/// Appends the skinned body (mesh, skin, node) to a model whose nodes 0..J-1
/// are the skeleton's joints and whose buffer 0 exists (see exports.hpp).
void add_body_mesh(tinygltf::Model& model, const Skeleton& sk, const BodyInstance& body, const Mat3& C,
                   const fs::path& path) {
  const int J = sk.size(), B = body.joint_count(), V = body.vertex_count(), T = body.triangle_count();
  if (V == 0 || T == 0) throw Error::in_file(path.string(), "glTF: the body has no mesh");
  if (static_cast<int>(body.rest_joints.size()) != B || static_cast<int>(body.weights.size()) != V ||
      static_cast<int>(body.rest_normals.size()) != V)
    throw Error::in_file(path.string(), "glTF: the body's rig, weights and mesh differ in size");
  // Rig joint -> skeleton joint: same name, else the nearest bound ancestor, else the root.
  std::vector<int> bound(B, -1), target(B, 0);
  for (int b = 0; b < B; ++b)
    if (auto j = sk.find(body.skeleton.name(b))) bound[b] = *j;
  for (int b = 0; b < B; ++b) {
    int a = b;
    while (a >= 0 && bound[a] < 0) a = body.skeleton.parent(a);
    target[b] = a >= 0 ? bound[a] : 0;
  }
  // Bind matrix of skin joint j: translation to the bound rig joint's rest position.
  std::vector<int> rig_of(J, -1);
  for (int b = 0; b < B; ++b)
    if (bound[b] >= 0 && rig_of[bound[b]] < 0) rig_of[bound[b]] = b;
  for (int b = 0; b < B; ++b)  // unbound rig joints take their target's bind
    if (rig_of[target[b]] < 0) rig_of[target[b]] = b;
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
    tinygltf::Accessor a;
    a.bufferView = view_index;
    a.componentType = component;
    a.count = count;
    a.type = type;
    a.minValues = std::move(mn);
    a.maxValues = std::move(mx);
    model.accessors.push_back(a);
    return static_cast<int>(model.accessors.size() - 1);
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
  // Influences remapped to skeleton joints (merged when two rig joints share one),
  // top 4 by weight, renormalised.
  const bool wide = J > 256;
  std::vector<std::array<std::uint16_t, 4>> vj(V);
  std::vector<std::array<float, 4>> vw(V);
  for (int i = 0; i < V; ++i) {
    std::map<int, float> acc;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      const float w = body.weights.weights[i][k];
      if (w > 0) acc[target[body.weights.joints[i][k]]] += w;
    }
    std::vector<std::pair<float, int>> top;
    for (auto [j, w] : acc) top.push_back({w, j});
    std::sort(top.begin(), top.end(), [](auto a, auto b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
    if (top.size() > 4) top.resize(4);
    float sum = 0;
    for (auto& t : top) sum += t.first;
    if (!(sum > 0)) top = {{1.f, target[body.vertex_dominant_joint.empty() ? 0 : body.vertex_dominant_joint[i]]}}, sum = 1;
    vj[i] = {0, 0, 0, 0};
    vw[i] = {0, 0, 0, 0};
    for (size_t k = 0; k < top.size(); ++k) vj[i][k] = static_cast<std::uint16_t>(top[k].second), vw[i][k] = top[k].first / sum;
  }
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
    tinygltf::Accessor a;
    a.bufferView = view_index;
    a.byteOffset = 0;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = count;
    a.type = type;
    a.minValues = std::move(mn);
    a.maxValues = std::move(mx);
    model.accessors.push_back(a);
    return static_cast<int>(model.accessors.size() - 1);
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
  {
    tinygltf::AnimationSampler s;
    s.input = times;
    s.output = trans;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = 0;
    ch.target_node = 0;
    ch.target_path = "translation";
    anim.channels.push_back(ch);
  }
  for (int j = 0; j < J; ++j) {
    const int r = accessor(view(rot0 + static_cast<size_t>(j) * F * 16, static_cast<size_t>(F) * 16), TINYGLTF_TYPE_VEC4, F);
    tinygltf::AnimationSampler s;
    s.input = times;
    s.output = r;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim.samplers.size() - 1);
    ch.target_node = j;
    ch.target_path = "rotation";
    anim.channels.push_back(ch);
  }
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
