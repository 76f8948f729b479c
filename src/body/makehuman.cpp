#include "openmocap/body/makehuman.hpp"

#include <algorithm>
#include <charconv>
#include <map>
#include <mutex>
#include <unordered_map>

#include <cstring>

#include "openmocap/body/skinning.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/io/obj.hpp"
#include "openmocap/skeleton/joint_names.hpp"

namespace omc {
namespace {

constexpr const char* kMesh = "mesh/base.obj.gz";
constexpr const char* kRig = "rigs/mpfb2/rig.cmu_mb.json";
constexpr const char* kWeights = "rigs/mpfb2/weights.cmu_mb.json.gz";

/// MakeHuman dm, Y up, +Z front -> metres, Z up, front -Y.
inline Vec3 to_world(const Vec3& p) { return 0.1 * Vec3(p.x(), -p.z(), p.y()); }

struct Factor {
  const char* name;
  double w;
};

std::vector<Factor> age_factors(double a) {
  if (a < 0.1875 - 1e-12)
    throw Error("MakeHuman body: age " + std::to_string(a) +
                " is below 0.1875 (10 years); the baby targets it needs are not shipped");
  std::vector<Factor> f;
  if (a < 0.5) {
    double young = std::max(0.0, (a - 0.1875) / 0.3125);
    double child = std::max(0.0, std::min(1.0, a / 0.1875) - young);
    f = {{"child", child}, {"young", young}};
  } else {
    double old = 2 * a - 1;
    f = {{"young", 1 - old}, {"old", old}};
  }
  return f;
}

std::vector<Factor> three_level(double v, const char* lo, const char* mid, const char* hi) {
  if (v < 0.5) return {{lo, 1 - 2 * v}, {mid, 2 * v}};
  return {{mid, 2 - 2 * v}, {hi, 2 * v - 1}};
}

std::vector<Factor> nonzero(std::vector<Factor> f) {
  std::erase_if(f, [](const Factor& x) { return !(x.w > 0); });
  return f;
}

struct Endpoint {
  std::vector<int> vertices;  // mean of these (0-based into the full OBJ vertex list)
};

struct Bone {
  std::string name;
  int parent = -1;
  Endpoint head, tail;
};

}  // namespace

std::vector<MacroTargetWeight> macro_target_weights(const BodyShape& s) {
  s.validate();
  const double rsum = s.african + s.asian + s.caucasian;
  auto gender = nonzero({{"female", 1 - s.gender}, {"male", s.gender}});
  auto age = nonzero(age_factors(s.age));
  auto muscle = nonzero(three_level(s.muscle, "minmuscle", "averagemuscle", "maxmuscle"));
  auto weight = nonzero(three_level(s.weight, "minweight", "averageweight", "maxweight"));
  auto race = nonzero({{"african", s.african / rsum}, {"asian", s.asian / rsum}, {"caucasian", s.caucasian / rsum}});
  std::vector<Factor> height, prop;
  if (s.height < 0.5) height = nonzero({{"minheight", 1 - 2 * s.height}});
  else height = nonzero({{"maxheight", 2 * s.height - 1}});
  if (s.proportions < 0.5) prop = nonzero({{"uncommonproportions", 1 - 2 * s.proportions}});
  else prop = nonzero({{"idealproportions", 2 * s.proportions - 1}});
  auto cup = nonzero(three_level(s.cupsize, "mincup", "averagecup", "maxcup"));
  auto firm = nonzero(three_level(s.firmness, "minfirmness", "averagefirmness", "maxfirmness"));

  std::vector<MacroTargetWeight> out;
  const std::string md = "targets/macrodetails/";
  for (auto& r : race)
    for (auto& g : gender)
      for (auto& a : age) out.push_back({md + r.name + "-" + g.name + "-" + a.name + ".target.gz", r.w * g.w * a.w});
  for (auto& g : gender)
    for (auto& a : age)
      for (auto& m : muscle)
        for (auto& w : weight) {
          const std::string gamw = std::string(g.name) + "-" + a.name + "-" + m.name + "-" + w.name;
          const double base = g.w * a.w * m.w * w.w;
          out.push_back({md + "universal-" + gamw + ".target.gz", base});
          for (auto& h : height) out.push_back({md + "height/" + gamw + "-" + h.name + ".target.gz", base * h.w});
          for (auto& p : prop) out.push_back({md + "proportions/" + gamw + "-" + p.name + ".target.gz", base * p.w});
          if (std::string_view(g.name) == "female")
            for (auto& c : cup)
              for (auto& f : firm) {
                if (std::string_view(c.name) == "averagecup" && std::string_view(f.name) == "averagefirmness") continue;
                out.push_back({"targets/breast/" + gamw + "-" + c.name + "-" + f.name + ".target.gz", base * c.w * f.w});
              }
        }
  std::erase_if(out, [](const MacroTargetWeight& t) { return !(t.weight > 1e-12); });
  return out;
}

MorphTarget parse_target(std::string_view text, const std::string& source, int vertex_count) {
  MorphTarget t;
  t.indices.reserve(text.size() / 32);
  t.offsets.reserve(text.size() / 32);
  std::int64_t line = 0;
  const char* p = text.data();
  const char* end = p + text.size();
  auto skip_ws = [&](const char*& q, const char* e) {
    while (q < e && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
  };
  while (p < end) {
    ++line;
    const char* e = static_cast<const char*>(memchr(p, '\n', end - p));
    if (!e) e = end;
    const char* q = p;
    skip_ws(q, e);
    if (q < e && *q != '#') {
      int idx = -1;
      auto r = std::from_chars(q, e, idx);
      if (r.ec != std::errc() || (r.ptr < e && *r.ptr != ' ' && *r.ptr != '\t'))
        throw Error::at_line(source, line, "expected 'index dx dy dz'");
      if (idx < 0 || idx >= vertex_count)
        throw Error::at_line(source, line, "vertex index " + std::to_string(idx) + " out of range (" +
                                               std::to_string(vertex_count) + " vertices)");
      q = r.ptr;
      Vec3f d;
      for (int k = 0; k < 3; ++k) {
        skip_ws(q, e);
        auto rr = std::from_chars(q, e, d[k]);
        if (rr.ec != std::errc()) throw Error::at_line(source, line, "expected 'index dx dy dz'");
        q = rr.ptr;
      }
      skip_ws(q, e);
      if (q < e) throw Error::at_line(source, line, "extra text after 'index dx dy dz'");
      t.indices.push_back(idx);
      t.offsets.push_back(d);
    }
    p = e + 1;
  }
  return t;
}

struct MakeHumanModel::Impl {
  std::filesystem::path dir;
  std::vector<Vec3> base;                     // all OBJ vertices, dm
  std::vector<int> body_vertices;             // render vertex -> OBJ vertex
  std::vector<std::array<int, 3>> triangles;  // render indices
  std::vector<Bone> bones;                    // canonical order
  SkinWeights weights;                        // per render vertex, canonical joint indices
  mutable std::mutex mutex;
  mutable std::unordered_map<std::string, std::shared_ptr<const MorphTarget>> cache;

  std::shared_ptr<const MorphTarget> target(const std::string& rel) const {
    {
      std::lock_guard lock(mutex);
      if (auto it = cache.find(rel); it != cache.end()) return it->second;
    }
    auto path = dir / rel;
    if (!std::filesystem::exists(path)) throw Error::in_file(path.string(), "missing MakeHuman target file");
    auto t = std::make_shared<const MorphTarget>(parse_target(read_file(path), path.string(), int(base.size())));
    std::lock_guard lock(mutex);
    return cache.emplace(rel, std::move(t)).first->second;
  }
};

const std::vector<std::string>& MakeHumanModel::required_files() {
  static const std::vector<std::string> files{kMesh, kRig, kWeights};
  return files;
}

const std::filesystem::path& MakeHumanModel::assets_dir() const { return impl_->dir; }

MakeHumanModel::~MakeHumanModel() = default;

MakeHumanModel::MakeHumanModel(const std::filesystem::path& dir, const BodyShape& shape) : impl_(new Impl) {
  default_shape_ = shape;
  auto& I = *impl_;
  I.dir = dir;
  for (const auto& f : required_files())
    if (!std::filesystem::is_regular_file(dir / f))
      throw Error::in_file((dir / f).string(), "missing MakeHuman asset file");

  // Mesh: the body group is the render mesh; joint cubes give joint positions.
  const auto mesh_path = (dir / kMesh).string();
  ObjMesh obj = read_obj(dir / kMesh);
  I.base = obj.positions;
  const int body = obj.find_group("body");
  if (body < 0) throw Error::in_file(mesh_path, "no 'body' group");
  I.body_vertices = obj.group_vertices(body);
  std::vector<int> remap(obj.positions.size(), -1);
  for (size_t i = 0; i < I.body_vertices.size(); ++i) remap[I.body_vertices[i]] = int(i);
  for (auto& t : obj.triangles)
    if (t.group == body) I.triangles.push_back({remap[t.v[0]], remap[t.v[1]], remap[t.v[2]]});

  // Rig.
  const auto rig_path = (dir / kRig).string();
  Json rig = load_json(dir / kRig);
  const auto& names = canonical_cmu_joints();
  auto endpoint = [&](const Json& j, const std::string& bone, const char* which) {
    const std::string ctx = "bone " + bone + " " + which;
    auto strategy = json_get<std::string>(j, "strategy", rig_path, ctx);
    Endpoint e;
    if (strategy == "CUBE") {
      auto cube = json_get<std::string>(j, "cube_name", rig_path, ctx);
      int g = obj.find_group(cube);
      if (g < 0) throw Error::in_file(rig_path, ctx + " names an unknown cube '" + cube + "'");
      e.vertices = obj.group_vertices(g);
    } else if (strategy == "MEAN") {
      e.vertices = json_get<std::vector<int>>(j, "vertex_indices", rig_path, ctx);
      if (e.vertices.empty()) throw Error::in_file(rig_path, ctx + ": empty vertex_indices");
      for (int v : e.vertices)
        if (v < 0 || v >= int(I.base.size()))
          throw Error::in_file(rig_path, ctx + ": vertex index " + std::to_string(v) + " out of range");
    } else {
      throw Error::in_file(rig_path, ctx + ": unsupported endpoint strategy '" + strategy + "'");
    }
    return e;
  };
  for (const auto& name : names) {
    if (!rig.is_object() || !rig.contains(name)) throw Error::in_file(rig_path, "missing bone '" + name + "'");
    const Json& b = rig[name];
    Bone bone;
    bone.name = name;
    auto parent = json_get<std::string>(b, "parent", rig_path, "bone " + name);
    if (!parent.empty()) {
      auto it = std::find(names.begin(), names.end(), parent);
      if (it == names.end() || it - names.begin() >= int(I.bones.size()))
        throw Error::in_file(rig_path, "bone " + name + ": parent '" + parent + "' is not an earlier CMU bone");
      bone.parent = int(it - names.begin());
    } else if (!I.bones.empty()) {
      throw Error::in_file(rig_path, "bone " + name + " has no parent (only the root may)");
    }
    if (!b.contains("head") || !b.contains("tail"))
      throw Error::in_file(rig_path, "bone " + name + " lacks head or tail");
    bone.head = endpoint(b["head"], name, "head");
    bone.tail = endpoint(b["tail"], name, "tail");
    I.bones.push_back(std::move(bone));
  }

  // Weights: restricted to body vertices, top-k, renormalised.
  const auto w_path = (dir / kWeights).string();
  Json wj = load_json(dir / kWeights);
  if (!wj.is_object() || !wj.contains("weights") || !wj["weights"].is_object())
    throw Error::in_file(w_path, "missing object 'weights'");
  const size_t nv = I.body_vertices.size();
  std::vector<std::vector<std::pair<float, int>>> per(nv);
  for (auto& [bone, list] : wj["weights"].items()) {
    auto it = std::find(names.begin(), names.end(), bone);
    if (it == names.end()) throw Error::in_file(w_path, "weights for unknown bone '" + bone + "'");
    const int j = int(it - names.begin());
    if (!list.is_array()) throw Error::in_file(w_path, "weights of bone " + bone + " are not a list");
    for (size_t k = 0; k < list.size(); ++k) {
      const Json& e = list[k];
      if (!e.is_array() || e.size() != 2 || !e[0].is_number_integer() || !e[1].is_number())
        throw Error::in_file(w_path, "bone " + bone + " entry " + std::to_string(k) + ": expected [vertex, weight]");
      long long v = e[0].get<long long>();
      if (v < 0 || v >= (long long)I.base.size())
        throw Error::in_file(w_path, "bone " + bone + " entry " + std::to_string(k) + ": vertex out of range");
      if (remap[v] >= 0 && e[1].get<double>() > 0) per[remap[v]].push_back({e[1].get<float>(), j});
    }
  }
  I.weights.joints.resize(nv);
  I.weights.weights.resize(nv);
  for (size_t i = 0; i < nv; ++i) {
    auto& l = per[i];
    if (l.empty()) throw Error::in_file(w_path, "body vertex " + std::to_string(i) + " has no weights");
    std::sort(l.begin(), l.end(), [](auto& a, auto& b) { return a.first > b.first; });
    float sum = 0;
    const int n = std::min<int>(int(l.size()), SkinWeights::kMaxInfluences);
    for (int k = 0; k < n; ++k) sum += l[k].first;
    I.weights.joints[i].fill(0);
    I.weights.weights[i].fill(0.f);
    for (int k = 0; k < n; ++k) {
      I.weights.joints[i][k] = static_cast<std::uint16_t>(l[k].second);
      I.weights.weights[i][k] = l[k].first / sum;
    }
  }
}

namespace {
/// T-pose targets (world): CMU ASF directions with all AMC angles zero.
/// Returns false for bones that keep their world orientation (identity) or
/// inherit (thumbs).
enum class Correction { Keep, Inherit, Direction };
Correction tpose_rule(const std::string& n, Vec3& dir) {
  const bool left = n.rfind("Left", 0) == 0;
  const double sx = left ? 1.0 : -1.0;
  static const char* arm[] = {"Arm", "ForeArm", "Hand", "FingerBase", "HandFinger1"};
  for (const char* a : arm)
    if (n == std::string(left ? "Left" : "Right") + a) {
      dir = Vec3(sx, 0, 0);
      return Correction::Direction;
    }
  if (n == std::string(left ? "Left" : "Right") + "UpLeg" || n == std::string(left ? "Left" : "Right") + "Leg") {
    dir = Vec3(sx * 0.34202, 0, -0.939693);  // CMU femur/tibia: 20 degrees out from vertical
    return Correction::Direction;
  }
  if (n == "LThumb" || n == "RThumb") return Correction::Inherit;
  return Correction::Keep;  // spine, neck, head, clavicles, hip joints, feet, toes
}
}  // namespace

std::shared_ptr<const BodyInstance> MakeHumanModel::build(const BodyShape& shape) const {
  const auto& I = *impl_;
  auto targets = macro_target_weights(shape);
  std::vector<Vec3> pos = I.base;
  for (const auto& tw : targets) {
    auto t = I.target(tw.path);
    const float w = float(tw.weight);
    for (size_t k = 0; k < t->indices.size(); ++k) pos[t->indices[k]] += (w * t->offsets[k]).cast<double>();
  }
  auto mean = [&](const Endpoint& e) {
    Vec3 m = Vec3::Zero();
    for (int v : e.vertices) m += pos[v];
    return to_world(m / double(e.vertices.size()));
  };
  const int nj = int(I.bones.size());
  std::vector<Vec3> head(nj), tail(nj);
  for (int j = 0; j < nj; ++j) head[j] = mean(I.bones[j].head), tail[j] = mean(I.bones[j].tail);

  // Re-pose A-pose -> CMU T-pose: world rotation per bone, relative minimal
  // rotation on top of the parent's for the corrected bones.
  std::vector<Quat> Q(nj, Quat::Identity());
  std::vector<Vec3> nhead(nj), ntail(nj);
  for (int j = 0; j < nj; ++j) {
    const int p = I.bones[j].parent;
    const Quat Qp = p < 0 ? Quat::Identity() : Q[p];
    Vec3 dir;
    switch (tpose_rule(I.bones[j].name, dir)) {
      case Correction::Keep: Q[j] = Quat::Identity(); break;
      case Correction::Inherit: Q[j] = Qp; break;
      case Correction::Direction: {
        Vec3 d = Qp * (tail[j] - head[j]);
        Q[j] = (Quat::FromTwoVectors(d, dir) * Qp).normalized();
        break;
      }
    }
    nhead[j] = p < 0 ? head[j] : Vec3(nhead[p] + Qp * (head[j] - head[p]));
    ntail[j] = nhead[j] + Q[j] * (tail[j] - head[j]);
  }
  std::vector<Mat34f> M(nj);
  for (int j = 0; j < nj; ++j) {
    Mat3 R = Q[j].toRotationMatrix();
    M[j].leftCols<3>() = R.cast<float>();
    M[j].col(3) = (nhead[j] - R * head[j]).cast<float>();
  }

  auto b = std::make_shared<BodyInstance>();
  b->kind = BodyKind::MakeHuman;
  b->shape = shape;
  b->triangles = I.triangles;
  b->weights = I.weights;
  const size_t nv = I.body_vertices.size();
  b->rest_vertices.resize(nv);
  float zmin = 1e30f;
  for (size_t i = 0; i < nv; ++i) {
    Vec3f x = to_world(pos[I.body_vertices[i]]).cast<float>();
    Mat34f A = Mat34f::Zero();
    for (int k = 0; k < SkinWeights::kMaxInfluences; ++k) A += I.weights.weights[i][k] * M[I.weights.joints[i][k]];
    b->rest_vertices[i] = A.leftCols<3>() * x + A.col(3);
    zmin = std::min(zmin, b->rest_vertices[i].z());
  }
  // Floor at z = 0 at rest.
  for (auto& v : b->rest_vertices) v.z() -= zmin;
  const Vec3 lift(0, 0, zmin);
  b->rest_joints.resize(nj);
  b->rest_tails.resize(nj);
  for (int j = 0; j < nj; ++j) b->rest_joints[j] = nhead[j] - lift, b->rest_tails[j] = ntail[j] - lift;
  for (int j = 0; j < nj; ++j) {
    const int p = I.bones[j].parent;
    b->skeleton.add_joint(I.bones[j].name, p, p < 0 ? b->rest_joints[j] : Vec3(b->rest_joints[j] - b->rest_joints[p]));
  }
  for (int j = 0; j < nj; ++j)
    if (b->skeleton.children(j).empty()) b->skeleton.set_end_site(j, b->rest_tails[j] - b->rest_joints[j]);
  detail::finish_instance(*b);
  return b;
}

}  // namespace omc
