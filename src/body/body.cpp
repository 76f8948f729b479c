#include "openmocap/body/body.hpp"

#include <algorithm>
#include <cstdlib>

#include "openmocap/body/makehuman.hpp"
#include "openmocap/body/procedural.hpp"
#include "openmocap/core/error.hpp"

namespace omc {

const char* to_string(BodyKind kind) { return kind == BodyKind::MakeHuman ? "makehuman" : "procedural"; }

std::vector<float> BodyShape::vector() const {
  return {float(gender), float(age), float(muscle), float(weight), float(height), float(proportions),
          float(cupsize), float(firmness)};
}

void BodyShape::validate() const {
  const std::pair<const char*, double> values[] = {
      {"gender", gender},   {"age", age},           {"muscle", muscle},     {"weight", weight},
      {"height", height},   {"proportions", proportions}, {"cupsize", cupsize}, {"firmness", firmness},
      {"african", african}, {"asian", asian},       {"caucasian", caucasian}};
  for (auto& [name, v] : values)
    if (!(v >= 0.0 && v <= 1.0)) throw Error(std::string("body shape: ") + name + " = " + std::to_string(v) + " is outside [0, 1]");
  if (african + asian + caucasian <= 0) throw Error("body shape: the race values sum to 0");
}

double BodyInstance::height() const {
  float h = 0;
  for (auto& v : rest_vertices) h = std::max(h, v.z());
  return h;
}

Pose BodyInstance::rest_pose() const {
  std::vector<Quat> rot(skeleton.size(), Quat::Identity());
  Pose pose;
  forward_kinematics(skeleton, rot, rest_joints.empty() ? Vec3::Zero() : rest_joints[0], pose);
  return pose;
}

std::filesystem::path default_makehuman_dir() {
  if (const char* env = std::getenv("OPENMOCAP_DATA"); env && *env)
    return std::filesystem::path(env) / "body" / "makehuman";
  return std::filesystem::path("..") / "shared" / "data" / "body" / "makehuman";
}

std::unique_ptr<BodyModel> make_body(BodyKind kind, const BodyOptions& options) {
  options.shape.validate();
  if (kind == BodyKind::Procedural) return std::make_unique<ProceduralModel>(options.shape);
  auto dir = options.makehuman_dir.empty() ? default_makehuman_dir() : options.makehuman_dir;
  return std::make_unique<MakeHumanModel>(dir, options.shape);
}

bool makehuman_available(const std::filesystem::path& dir) {
  std::error_code ec;
  for (const auto& f : MakeHumanModel::required_files())
    if (!std::filesystem::is_regular_file(dir / f, ec)) return false;
  return std::filesystem::is_directory(dir / "targets" / "macrodetails", ec);
}

std::unique_ptr<BodyModel> make_default_body(const BodyOptions& options) {
  auto dir = options.makehuman_dir.empty() ? default_makehuman_dir() : options.makehuman_dir;
  return make_body(makehuman_available(dir) ? BodyKind::MakeHuman : BodyKind::Procedural, options);
}

namespace detail {

void compute_normals(const std::vector<Vec3f>& v, const std::vector<std::array<int, 3>>& tris,
                     std::vector<Vec3f>& n) {
  n.assign(v.size(), Vec3f::Zero());
  for (auto& t : tris) {
    Vec3f fn = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);  // length = 2 x area
    for (int k = 0; k < 3; ++k) n[t[k]] += fn;
  }
  for (auto& x : n) {
    float l = x.norm();
    x = l > 0 ? Vec3f(x / l) : Vec3f(0, 0, 1);
  }
}

void finish_instance(BodyInstance& b) {
  const int nv = b.vertex_count();
  compute_normals(b.rest_vertices, b.triangles, b.rest_normals);
  b.vertex_dominant_joint.assign(nv, 0);
  for (int i = 0; i < nv; ++i) {
    auto& j = b.weights.joints[i];
    auto& w = b.weights.weights[i];
    // sort by decreasing weight, renormalise
    std::array<int, SkinWeights::kMaxInfluences> order{};
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](int a, int c) { return w[a] > w[c]; });
    auto j0 = j;
    auto w0 = w;
    float sum = 0;
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
      j[k] = w0[order[k]] > 0 ? j0[order[k]] : 0;
      w[k] = std::max(0.f, w0[order[k]]);
      sum += w[k];
    }
    if (sum <= 0) throw Error("body: vertex " + std::to_string(i) + " has no skinning weight");
    for (auto& x : w) x /= sum;
    b.vertex_dominant_joint[i] = j[0];
  }
  const int nj = b.joint_count();
  std::vector<float> acc(nj);
  b.triangle_dominant_joint.assign(b.triangles.size(), 0);
  for (size_t t = 0; t < b.triangles.size(); ++t) {
    int best = 0;
    float bw = -1;
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
        int v = b.triangles[t][c];
        acc[b.weights.joints[v][k]] += b.weights.weights[v][k];
      }
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) {
        int jj = b.weights.joints[b.triangles[t][c]][k];
        if (acc[jj] > bw) bw = acc[jj], best = jj;
      }
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) acc[b.weights.joints[b.triangles[t][c]][k]] = 0;
    b.triangle_dominant_joint[t] = best;
  }
  b.triangle_rigid_joint.assign(b.triangles.size(), -1);
  for (size_t t = 0; t < b.triangles.size(); ++t) {
    const auto& tri = b.triangles[t];
    const int j = b.weights.joints[tri[0]][0];
    bool rigid = true;
    for (int c = 0; c < 3; ++c) {
      const int v = tri[c];
      // Exactly one influence: skin_vertices then applies that joint's matrix alone.
      rigid = rigid && b.weights.joints[v][0] == j && b.weights.weights[v][1] == 0.f;
    }
    if (rigid) b.triangle_rigid_joint[t] = j;
  }
}

}  // namespace detail
}  // namespace omc
