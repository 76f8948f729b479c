// glTF export with a skinned body mesh (GltfExportOptions::body): read back
// with tinygltf, the skin and mesh accessors are complete and consistent, and
// skinning the stored rest mesh with the glTF's own frame-0 node transforms and
// inverse bind matrices reproduces the body module's LBS of the same pose.
// The procedural body needs no files; MakeHuman only with the shared data.
// The same body as the `mesh` field of the solve JSON / viewer page
// (body_mesh_json): the same binding as the glTF, and skinning the field's
// rest mesh with a frame's joints and world rotations (as the page packs
// them) reproduces the body's LBS.
#include <gtest/gtest.h>
// The same configuration as src/take/exports.cpp (which holds the implementation).
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <iostream>
#include <random>

#include "openmocap/body/body.hpp"
#include "openmocap/body/skinning.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/take/exports.hpp"
#include "openmocap/take/viewer_page.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using Mat4f = Eigen::Matrix4f;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

tinygltf::Model load(const fs::path& p) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  const bool ok = p.extension() == ".glb" ? loader.LoadBinaryFromFile(&m, &err, &warn, p.string())
                                          : loader.LoadASCIIFromFile(&m, &err, &warn, p.string());
  EXPECT_TRUE(ok) << err;
  return m;
}

/// Element `i` of a tightly packed accessor as floats (float, u8 or u16 components).
std::vector<float> element(const tinygltf::Model& m, int accessor, size_t i) {
  const auto& a = m.accessors[accessor];
  const auto& v = m.bufferViews[a.bufferView];
  const int n = tinygltf::GetNumComponentsInType(a.type);
  const int size = tinygltf::GetComponentSizeInBytes(a.componentType);
  const unsigned char* p = m.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset + i * n * size;
  std::vector<float> out(n);
  for (int k = 0; k < n; ++k) {
    if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
      std::memcpy(&out[k], p + k * 4, 4);
    } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
      out[k] = p[k];
    } else {
      std::uint16_t u;
      std::memcpy(&u, p + k * 2, 2);
      out[k] = u;
    }
  }
  return out;
}

/// A motion of the body's own skeleton: random local rotations up to ~35 degrees, a moved root.
Motion test_motion(const Skeleton& sk, const Vec3& root0, int frames) {
  Motion m = Motion::identity(frames, sk.size(), 60.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int f = 0; f < frames; ++f) {
    m.root_positions[f] = root0 + Vec3(0.3 + 0.01 * f, -0.2, 0.05);
    for (int j = 0; j < sk.size(); ++j)
      m.rotation(f, j) = Quat(Eigen::AngleAxisd(u(rng), Vec3(u(rng), u(rng), u(rng) + 0.1).normalized()));
  }
  return m;
}

struct SkinCheck {
  int vertices = 0;
  double max_weight_error = 0;
};

/// Counts and weights of the one skinned mesh (shared by every test).
SkinCheck check_skin(const tinygltf::Model& m, int joints, int vertices) {
  SkinCheck c;
  EXPECT_EQ(m.skins.size(), 1u);
  EXPECT_EQ(m.meshes.size(), 1u);
  if (m.skins.size() != 1 || m.meshes.size() != 1) return c;
  const auto& skin = m.skins[0];
  EXPECT_EQ(static_cast<int>(skin.joints.size()), joints);
  for (int j = 0; j < joints && j < static_cast<int>(skin.joints.size()); ++j) EXPECT_EQ(skin.joints[j], j);
  EXPECT_EQ(static_cast<int>(m.accessors[skin.inverseBindMatrices].count), joints);
  const auto& prim = m.meshes[0].primitives.at(0);
  for (const char* a : {"POSITION", "NORMAL", "JOINTS_0", "WEIGHTS_0"}) {
    EXPECT_TRUE(prim.attributes.count(a)) << a;
    if (prim.attributes.count(a)) { EXPECT_EQ(static_cast<int>(m.accessors[prim.attributes.at(a)].count), vertices) << a; }
  }
  const auto& pos = m.accessors[prim.attributes.at("POSITION")];
  EXPECT_EQ(pos.minValues.size(), 3u);
  EXPECT_EQ(pos.maxValues.size(), 3u);
  // The mesh node is untransformed and is a scene root.
  int mesh_node = -1;
  for (size_t n = 0; n < m.nodes.size(); ++n)
    if (m.nodes[n].mesh >= 0) mesh_node = static_cast<int>(n);
  EXPECT_GE(mesh_node, joints);
  if (mesh_node >= 0) {
    EXPECT_EQ(m.nodes[mesh_node].skin, 0);
    EXPECT_TRUE(m.nodes[mesh_node].translation.empty() && m.nodes[mesh_node].rotation.empty() &&
                m.nodes[mesh_node].scale.empty() && m.nodes[mesh_node].matrix.empty());
    const auto& roots = m.scenes[m.defaultScene].nodes;
    EXPECT_NE(std::find(roots.begin(), roots.end(), mesh_node), roots.end());
  }
  const int wa = prim.attributes.at("WEIGHTS_0"), ja = prim.attributes.at("JOINTS_0");
  for (int i = 0; i < vertices; ++i) {
    const auto w = element(m, wa, i), jj = element(m, ja, i);
    double s = 0;
    for (int k = 0; k < 4; ++k) {
      EXPECT_GE(w[k], 0.f);
      EXPECT_LT(jj[k], joints);
      s += w[k];
    }
    c.max_weight_error = std::max(c.max_weight_error, std::abs(s - 1.0));
  }
  c.vertices = vertices;
  return c;
}

/// World matrices of nodes 0..J-1 at keyframe 0 of the animation, from the glTF alone.
std::vector<Mat4f> frame0_world(const tinygltf::Model& m, int joints) {
  std::vector<Eigen::Vector3f> t(joints, Eigen::Vector3f::Zero());
  std::vector<Eigen::Quaternionf> r(joints, Eigen::Quaternionf::Identity());
  for (int j = 0; j < joints; ++j) {
    const auto& n = m.nodes[j];
    if (n.translation.size() == 3) t[j] = Eigen::Vector3f(n.translation[0], n.translation[1], n.translation[2]);
    if (n.rotation.size() == 4) r[j] = Eigen::Quaternionf(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
  }
  for (const auto& ch : m.animations.at(0).channels) {
    if (ch.target_node >= joints) continue;
    const auto v = element(m, m.animations[0].samplers[ch.sampler].output, 0);
    if (ch.target_path == "translation") t[ch.target_node] = Eigen::Vector3f(v[0], v[1], v[2]);
    if (ch.target_path == "rotation") r[ch.target_node] = Eigen::Quaternionf(v[3], v[0], v[1], v[2]).normalized();
  }
  std::vector<int> parent(joints, -1);
  for (int j = 0; j < joints; ++j)
    for (int c : m.nodes[j].children) parent[c] = j;
  std::vector<Mat4f> world(joints);
  std::vector<bool> done(joints, false);
  std::function<void(int)> eval = [&](int j) {
    if (done[j]) return;
    Mat4f local = Mat4f::Identity();
    local.topLeftCorner<3, 3>() = r[j].toRotationMatrix();
    local.topRightCorner<3, 1>() = t[j];
    if (parent[j] >= 0) eval(parent[j]);
    world[j] = parent[j] >= 0 ? Mat4f(world[parent[j]] * local) : local;
    done[j] = true;
  };
  for (int j = 0; j < joints; ++j) eval(j);
  return world;
}

TEST(GltfMesh, ProceduralBodyFollowsTheSkeletonLikeTheBodysOwnLbs) {
  const auto body = make_body(BodyKind::Procedural)->build();
  const Skeleton& sk = body->skeleton;
  const int J = sk.size(), V = body->vertex_count();
  const Motion motion = test_motion(sk, body->rest_joints[0], 5);
  const fs::path dir = test::temp_dir("gltf_mesh");
  for (bool binary : {false, true}) {
    SCOPED_TRACE(binary ? "glb" : "gltf");
    const fs::path p = dir / (binary ? "b.glb" : "b.gltf");
    GltfExportOptions o;
    o.binary = binary;
    o.body = body;
    export_gltf(p, sk, motion, o);
    const tinygltf::Model m = load(p);
    const SkinCheck c = check_skin(m, J, V);
    ASSERT_EQ(c.vertices, V);
    EXPECT_LT(c.max_weight_error, 1e-3);
    // The body's own LBS of frame 0, in glTF axes (Z up -> Y up: (x, y, z) -> (x, z, -y)).
    SkinWorkspace ws;
    skin(*body, forward_kinematics(sk, motion, 0), ws);
    const std::vector<Mat4f> world = frame0_world(m, J);
    const auto& prim = m.meshes[0].primitives[0];
    const int ibm = m.skins[0].inverseBindMatrices;
    std::vector<Mat4f> joint_matrix(J);
    for (int j = 0; j < J; ++j) {
      const auto e = element(m, ibm, j);
      joint_matrix[j] = world[j] * Eigen::Map<const Mat4f>(e.data());  // column-major, as glTF
    }
    double max_err = 0, max_moved = 0;
    for (int i = 0; i < V; ++i) {
      const auto pv = element(m, prim.attributes.at("POSITION"), i);
      const auto w = element(m, prim.attributes.at("WEIGHTS_0"), i);
      const auto jj = element(m, prim.attributes.at("JOINTS_0"), i);
      Eigen::Vector4f x(0, 0, 0, 0);
      for (int k = 0; k < 4; ++k) x += w[k] * (joint_matrix[static_cast<int>(jj[k])] * Eigen::Vector4f(pv[0], pv[1], pv[2], 1));
      const Vec3f& ref = ws.vertices[i];
      const Eigen::Vector3f expect(ref.x(), ref.z(), -ref.y());
      max_err = std::max<double>(max_err, (x.head<3>() - expect).norm());
      const Vec3f& rest = body->rest_vertices[i];
      max_moved = std::max<double>(max_moved, (expect - Eigen::Vector3f(rest.x(), rest.z(), -rest.y())).norm());
    }
    // The pose really moves the mesh (tens of cm), so a wrong bind or weight shows.
    EXPECT_GT(max_moved, 0.2);
    // float32 storage (positions, quaternions, IBMs) through ~10 chained joint
    // transforms of a ~2 m body: errors ~1e-6 m; 0.1 mm leaves margin while a
    // wrong bind matrix (cm-scale joint offsets) or weight is far above it.
    EXPECT_LT(max_err, 1e-4);
  }
}

TEST(GltfMesh, RigJointMissingFromTheSkeletonGoesToItsNearestAncestor) {
  const auto body = make_body(BodyKind::Procedural)->build();
  // Rename one skinned non-root rig joint in the exported skeleton: its rig
  // weight must go to the parent's skeleton joint (the renamed joint itself carries none).
  std::vector<int> dominant(body->joint_count(), 0);
  for (int d : body->vertex_dominant_joint) ++dominant[d];
  int b = -1;
  for (int j = 1; j < body->joint_count(); ++j)
    if (dominant[j] > 20 && body->skeleton.parent(j) > 0 && (b < 0 || dominant[j] > dominant[b])) b = j;
  ASSERT_GE(b, 0);
  Skeleton sk = body->skeleton;
  sk.set_name(b, "not_in_the_rig");
  const int parent = body->skeleton.parent(b);
  const fs::path p = test::temp_dir("gltf_mesh_missing") / "b.gltf";
  GltfExportOptions o;
  o.body = body;
  export_gltf(p, sk, test_motion(sk, body->rest_joints[0], 2), o);
  const tinygltf::Model m = load(p);
  const SkinCheck c = check_skin(m, sk.size(), body->vertex_count());
  ASSERT_EQ(c.vertices, body->vertex_count());
  EXPECT_LT(c.max_weight_error, 1e-3);
  const auto& prim = m.meshes.at(0).primitives.at(0);
  int to_parent = 0;
  for (int i = 0; i < body->vertex_count(); ++i) {
    const auto w = element(m, prim.attributes.at("WEIGHTS_0"), i);
    const auto jj = element(m, prim.attributes.at("JOINTS_0"), i);
    for (int k = 0; k < 4; ++k) EXPECT_FALSE(w[k] > 0 && static_cast<int>(jj[k]) == b) << "vertex " << i;
    if (body->vertex_dominant_joint[i] == b && static_cast<int>(jj[0]) == parent && w[0] > 0) ++to_parent;
  }
  EXPECT_GT(to_parent, 0);
}

TEST(GltfMesh, MakeHumanBodyCountsAndWeights) {
  OMC_REQUIRE_DATA();
  BodyOptions bo;
  bo.makehuman_dir = test::data_path("body/makehuman");
  ASSERT_TRUE(makehuman_available(bo.makehuman_dir)) << bo.makehuman_dir;
  const auto body = make_body(BodyKind::MakeHuman, bo)->build();
  const Skeleton& sk = body->skeleton;
  const fs::path p = test::temp_dir("gltf_mesh_mh") / "mh.glb";
  GltfExportOptions o;
  o.binary = true;
  o.body = body;
  export_gltf(p, sk, test_motion(sk, body->rest_joints[0], 3), o);
  const tinygltf::Model m = load(p);
  const SkinCheck c = check_skin(m, sk.size(), body->vertex_count());
  EXPECT_EQ(c.vertices, body->vertex_count());
  EXPECT_GT(c.vertices, 10000);
  EXPECT_LT(c.max_weight_error, 1e-3);
  // The same body as the viewer's mesh field.
  std::vector<std::string> names(sk.size());
  for (int j = 0; j < sk.size(); ++j) names[j] = sk.name(j);
  const Json mesh = body_mesh_json(*body, names, "makehuman");
  const BodyMeshData d = read_body_mesh_json(mesh, "mh");
  EXPECT_EQ(static_cast<int>(d.vertices.size()), body->vertex_count());
  EXPECT_EQ(static_cast<int>(d.triangles.size()), body->triangle_count());
  std::cout << "mesh field (makehuman): " << mesh.dump().size() << " bytes, " << d.vertices.size() << " vertices, "
            << d.triangles.size() << " triangles\n";
}

std::vector<std::string> names_of(const Skeleton& sk) {
  std::vector<std::string> n(sk.size());
  for (int j = 0; j < sk.size(); ++j) n[j] = sk.name(j);
  return n;
}

/// A solve result ("openmocap-solve", the keys the viewer reads) of `motion`
/// on `sk`: joints and world rotations (w, x, y, z) from FK, no markers.
Json solve_json_of(const Skeleton& sk, const Motion& motion) {
  Json j = {{"format", "openmocap-solve"}, {"fps", motion.fps}, {"frames", motion.frames},
            {"joint_names", names_of(sk)}, {"marker_names", Json::array()}};
  Json parents = Json::array(), joints = Json::array(), rotations = Json::array(), markers = Json::array();
  for (int b = 0; b < sk.size(); ++b) parents.push_back(sk.parent(b));
  for (int f = 0; f < motion.frames; ++f) {
    const Pose p = forward_kinematics(sk, motion, f);
    Json jf = Json::array(), rf = Json::array();
    for (int b = 0; b < sk.size(); ++b) {
      jf.push_back({p.positions[b].x(), p.positions[b].y(), p.positions[b].z()});
      const Quat& q = p.rotations[b];
      rf.push_back({q.w(), q.x(), q.y(), q.z()});
    }
    joints.push_back(jf);
    rotations.push_back(rf);
    markers.push_back(Json::array());
  }
  j["parents"] = parents;
  j["joints"] = joints;
  j["rotations"] = rotations;
  j["markers"] = markers;
  return j;
}

std::vector<float> f32_of(const Json& b64) {
  const auto bytes = base64_decode(b64.get<std::string>());
  EXPECT_TRUE(bytes.has_value());
  std::vector<float> v(bytes ? bytes->size() / 4 : 0);
  if (bytes) std::memcpy(v.data(), bytes->data(), v.size() * 4);
  return v;
}

TEST(BodyMeshJson, CountsWeightsAndTheSameBindingAsTheGltf) {
  const auto body = make_body(BodyKind::Procedural)->build();
  const Skeleton& sk = body->skeleton;
  const int J = sk.size(), V = body->vertex_count(), T = body->triangle_count();
  const Json mesh = body_mesh_json(*body, names_of(sk), "procedural");
  EXPECT_EQ(mesh["format"], "openmocap-body-mesh");
  EXPECT_EQ(mesh["kind"], "procedural");
  EXPECT_EQ(mesh["vertices"], V);
  EXPECT_EQ(mesh["triangles"], T);
  EXPECT_EQ(mesh["bind"].size(), static_cast<size_t>(J));
  const BodyMeshData d = read_body_mesh_json(mesh, "m.json");
  ASSERT_EQ(static_cast<int>(d.vertices.size()), V);
  ASSERT_EQ(static_cast<int>(d.triangles.size()), T);
  ASSERT_EQ(static_cast<int>(d.bind.size()), J);
  double max_sum_err = 0, max_rest_err = 0;
  for (int i = 0; i < V; ++i) {
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      EXPECT_LT(d.joints[i][k], J);
      EXPECT_GE(d.weights[i][k], 0.f);
      sum += d.weights[i][k];
    }
    max_sum_err = std::max(max_sum_err, std::abs(sum - 1));
    max_rest_err = std::max<double>(max_rest_err, (d.vertices[i] - body->rest_vertices[i]).norm());
  }
  EXPECT_LT(max_sum_err, 1e-5);
  EXPECT_EQ(max_rest_err, 0.0) << "float32 rest positions are stored exactly";
  for (int t = 0; t < T; ++t)
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(static_cast<int>(d.triangles[t][c]), body->triangles[t][c]);
      EXPECT_LT(d.triangles[t][c], static_cast<std::uint32_t>(V));
    }
  // Same skeleton, same rig: every joint is bound at its own rest position.
  for (int j = 0; j < J; ++j) EXPECT_LT((d.bind[j] - body->rest_joints[j]).norm(), 1e-6) << sk.name(j);
  // The glTF of the same body carries the same influences (one binding for both).
  const fs::path p = test::temp_dir("body_mesh_json") / "b.gltf";
  GltfExportOptions o;
  o.body = body;
  export_gltf(p, sk, test_motion(sk, body->rest_joints[0], 2), o);
  const tinygltf::Model m = load(p);
  const auto& prim = m.meshes.at(0).primitives.at(0);
  int differ = 0;
  for (int i = 0; i < V; ++i) {
    const auto w = element(m, prim.attributes.at("WEIGHTS_0"), i), jj = element(m, prim.attributes.at("JOINTS_0"), i);
    for (int k = 0; k < 4; ++k) differ += w[k] != d.weights[i][k] || static_cast<int>(jj[k]) != d.joints[i][k];
  }
  EXPECT_EQ(differ, 0);
}

TEST(BodyMeshJson, ThePagesSkinningOfEachFrameEqualsTheBodysLbs) {
  const auto body = make_body(BodyKind::Procedural)->build();
  const Skeleton& sk = body->skeleton;
  const int J = sk.size(), V = body->vertex_count(), F = 4;
  const Motion motion = test_motion(sk, body->rest_joints[0], F);
  Json solution = solve_json_of(sk, motion);
  solution["mesh"] = body_mesh_json(*body, names_of(sk), "procedural");
  // What `openmocap view` puts into the page: the mesh and the float32 joints and rotations.
  ViewerPageOptions vo;
  vo.source = "body.json";
  const Json page = viewer_page_data(solution, vo);
  ASSERT_TRUE(page.contains("mesh"));
  ASSERT_TRUE(page.contains("rotations"));
  const BodyMeshData d = read_body_mesh_json(page["mesh"], "page");
  const std::vector<float> joints = f32_of(page["joints"]), rotations = f32_of(page["rotations"]);
  ASSERT_EQ(joints.size(), static_cast<size_t>(F) * J * 3);
  ASSERT_EQ(rotations.size(), static_cast<size_t>(F) * J * 4);
  SkinWorkspace ws;
  for (int f = 0; f < F; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    std::vector<Vec3> p(J);
    std::vector<Quat> r(J);
    for (int j = 0; j < J; ++j) {
      const float* a = &joints[(static_cast<size_t>(f) * J + j) * 3];
      const float* q = &rotations[(static_cast<size_t>(f) * J + j) * 4];
      p[j] = Vec3(a[0], a[1], a[2]);
      r[j] = Quat(q[0], q[1], q[2], q[3]).normalized();
    }
    const std::vector<Vec3f> x = skin_body_mesh(d, p, r);
    skin(*body, forward_kinematics(sk, motion, f), ws);
    double max_err = 0, max_moved = 0;
    for (int i = 0; i < V; ++i) {
      max_err = std::max<double>(max_err, (x[i] - ws.vertices[i]).norm());
      max_moved = std::max<double>(max_moved, (ws.vertices[i] - body->rest_vertices[i]).norm());
    }
    EXPECT_GT(max_moved, 0.2) << "the pose must move the mesh for the check to mean anything";
    // float32 joints and rotations: ~1e-6 m; a wrong bind or weight is cm-scale.
    EXPECT_LT(max_err, 5e-4);
  }
}

TEST(GltfMesh, CliSolveWritesTheProceduralMeshAndRefusesMissingMakeHuman) {
  const fs::path dir = test::temp_dir("gltf_mesh_cli");
  const std::string cli = quote(test::cli_path());
  auto r = test::run_command(cli + " demo --out " + quote(dir / "demo"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path markers = dir / "demo" / "markers.npz";
  ASSERT_TRUE(fs::exists(markers));
  r = test::run_command(cli + " solve " + quote(markers) + " --out-dir " + quote(dir / "out") +
                        " --formats gltf,json --frames 20 --mesh procedural");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const fs::path g = dir / "out" / "markers.gltf";
  ASSERT_TRUE(fs::exists(g)) << r.output;
  const tinygltf::Model m = load(g);
  const auto body = make_body(BodyKind::Procedural)->build();
  int joints = 0;
  for (const auto& n : m.nodes) joints += n.mesh < 0;
  const SkinCheck c = check_skin(m, joints, body->vertex_count());
  EXPECT_EQ(joints, 31);
  EXPECT_LT(c.max_weight_error, 1e-3);
  // The JSON carries the same body for the viewer.
  const Json j = load_json(dir / "out" / "markers.json");
  ASSERT_TRUE(j.contains("mesh")) << "solve --mesh puts the body into the JSON";
  const BodyMeshData d = read_body_mesh_json(j["mesh"], "markers.json");
  EXPECT_EQ(static_cast<int>(d.vertices.size()), body->vertex_count());
  EXPECT_EQ(d.joint_names, j["joint_names"].get<std::vector<std::string>>());
  std::cout << "mesh field (procedural): " << j["mesh"].dump().size() << " bytes\n";
  // Without --mesh: no mesh, as before.
  r = test::run_command(cli + " solve " + quote(markers) + " --out-dir " + quote(dir / "plain") +
                        " --formats gltf,json --frames 5");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(load(dir / "plain" / "markers.gltf").meshes.empty());
  EXPECT_FALSE(load_json(dir / "plain" / "markers.json").contains("mesh"));
  if (viewer_bundle_available()) {
    // `view` inlines it; `--mesh none` drops it.
    r = test::run_command(cli + " view " + quote(dir / "out" / "markers.json") + " --out " + quote(dir / "page.html"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("procedural body mesh"), std::string::npos) << r.output;
    const std::string html = read_file(dir / "page.html");
    EXPECT_NE(html.find("\"openmocap-body-mesh\""), std::string::npos);
    std::cout << "page with the procedural body (20 frames): " << html.size() << " bytes\n";
    r = test::run_command(cli + " view " + quote(dir / "out" / "markers.json") + " --mesh none --out " +
                          quote(dir / "none.html"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(read_file(dir / "none.html").find("openmocap-body-mesh"), std::string::npos);
  }
  // MakeHuman without its assets: one clear error naming the folder, exit 1.
  const fs::path none = dir / "no_makehuman_here";
  r = test::run_command(cli + " solve " + quote(markers) + " --out-dir " + quote(dir / "mh") +
                        " --formats gltf --frames 5 --mesh makehuman --makehuman " + quote(none));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(none.string()), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "mh" / "markers.gltf"));
}

}  // namespace
}  // namespace omc
