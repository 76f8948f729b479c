#include "openmocap/body/procedural.hpp"

#include <algorithm>
#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/rotation.hpp"
#include "openmocap/skeleton/joint_names.hpp"

namespace omc {
namespace {

struct Part {
  int bone;        // primary bone
  Vec3 a, b;       // axis end points (world)
  double ra, rb;   // radii at a and b
  double flat;     // depth (Y) scale of the cross-section, 1 = round
};

// Segment distance.
double seg_dist(const Vec3& p, const Vec3& a, const Vec3& b) {
  Vec3 ab = b - a;
  double l2 = ab.squaredNorm();
  double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

}  // namespace

ProceduralModel::ProceduralModel(const BodyShape& shape, const ProceduralOptions& options) : options_(options) {
  default_shape_ = shape;
  if (options.segments_around < 6 || options.cap_rings < 2 || options.body_rings < 1)
    throw Error("procedural body: too few segments or rings");
}

std::shared_ptr<const BodyInstance> ProceduralModel::build(const BodyShape& s) const {
  s.validate();
  const auto& names = canonical_cmu_joints();
  auto idx = [&](const char* n) { return int(std::find(names.begin(), names.end(), n) - names.begin()); };
  const double H = 1.50 + 0.40 * s.height;                        // stature, metres
  const double k = H / 1.70;                                      // length scale
  const double girth = (1.0 + 0.45 * (s.weight - 0.5) + 0.2 * (s.muscle - 0.5)) * k;
  const double shoulder = 1.0 + 0.12 * (s.gender - 0.5);          // shoulder width factor
  const double hip = 1.0 - 0.10 * (s.gender - 0.5);               // hip width factor
  const double leg = 1.0 + 0.06 * (s.proportions - 0.5);          // leg length factor

  // Joint positions for the T-pose (before the floor shift), world frame.
  const int nj = int(names.size());
  std::vector<Vec3> J(nj, Vec3::Zero()), T(nj, Vec3::Zero());
  const double s20 = 0.34202, c20 = 0.939693;
  const double thigh = 0.43 * k * leg, shin = 0.42 * k * leg;
  J[idx("Hips")] = Vec3(0, 0, 0);
  J[idx("LHipJoint")] = J[idx("RHipJoint")] = Vec3(0, 0, 0);
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1 : -1;
    const std::string L = side == 0 ? "Left" : "Right";
    auto id = [&](const std::string& n) { return idx(n.c_str()); };
    J[id(L + "UpLeg")] = Vec3(sx * 0.09 * k * hip, 0.0, -0.06 * k);
    J[id(L + "Leg")] = J[id(L + "UpLeg")] + thigh * Vec3(sx * s20, 0, -c20);
    J[id(L + "Foot")] = J[id(L + "Leg")] + shin * Vec3(sx * s20, 0, -c20);
    J[id(L + "ToeBase")] = J[id(L + "Foot")] + k * Vec3(0, -0.13, -0.05);
    T[id(L + "ToeBase")] = J[id(L + "ToeBase")] + k * Vec3(0, -0.05, 0);
    J[id(L + "Shoulder")] = Vec3(sx * 0.02 * k, 0, 0.47 * k);
    J[id(L + "Arm")] = Vec3(sx * 0.18 * k * shoulder, 0, 0.47 * k);
    J[id(L + "ForeArm")] = J[id(L + "Arm")] + Vec3(sx * 0.28 * k, 0, 0);
    J[id(L + "Hand")] = J[id(L + "ForeArm")] + Vec3(sx * 0.25 * k, 0, 0);
    J[id(L + "FingerBase")] = J[id(L + "Hand")] + Vec3(sx * 0.07 * k, 0, 0);
    J[id(L + "HandFinger1")] = J[id(L + "FingerBase")] + Vec3(sx * 0.035 * k, 0, 0);
    T[id(L + "HandFinger1")] = J[id(L + "HandFinger1")] + Vec3(sx * 0.06 * k, 0, 0);
    const char* th = side == 0 ? "LThumb" : "RThumb";
    J[idx(th)] = J[id(L + "Hand")] + k * Vec3(sx * 0.025, -0.02, 0);
    T[idx(th)] = J[idx(th)] + k * 0.05 * Vec3(sx * 0.707, -0.707, 0);
  }
  J[idx("LowerBack")] = Vec3(0, 0, 0.05 * k);
  J[idx("Spine")] = Vec3(0, 0, 0.17 * k);
  J[idx("Spine1")] = Vec3(0, 0, 0.30 * k);
  J[idx("Neck")] = Vec3(0, 0, 0.50 * k);
  J[idx("Neck1")] = Vec3(0, 0, 0.57 * k);
  J[idx("Head")] = Vec3(0, 0, 0.63 * k);
  T[idx("Head")] = Vec3(0, 0, 0.70 * k);
  // Tails of non-leaves: the first child's head (Hips -> LowerBack).
  Skeleton tmp;
  std::vector<int> parent(nj, -1);
  {
    // parents follow the cmu_mb hierarchy
    const std::pair<const char*, const char*> pc[] = {
        {"LHipJoint", "Hips"}, {"LeftUpLeg", "LHipJoint"}, {"LeftLeg", "LeftUpLeg"}, {"LeftFoot", "LeftLeg"},
        {"LeftToeBase", "LeftFoot"}, {"RHipJoint", "Hips"}, {"RightUpLeg", "RHipJoint"}, {"RightLeg", "RightUpLeg"},
        {"RightFoot", "RightLeg"}, {"RightToeBase", "RightFoot"}, {"LowerBack", "Hips"}, {"Spine", "LowerBack"},
        {"Spine1", "Spine"}, {"Neck", "Spine1"}, {"Neck1", "Neck"}, {"Head", "Neck1"},
        {"LeftShoulder", "Spine1"}, {"LeftArm", "LeftShoulder"}, {"LeftForeArm", "LeftArm"},
        {"LeftHand", "LeftForeArm"}, {"LeftFingerBase", "LeftHand"}, {"LeftHandFinger1", "LeftFingerBase"},
        {"LThumb", "LeftHand"}, {"RightShoulder", "Spine1"}, {"RightArm", "RightShoulder"},
        {"RightForeArm", "RightArm"}, {"RightHand", "RightForeArm"}, {"RightFingerBase", "RightHand"},
        {"RightHandFinger1", "RightFingerBase"}, {"RThumb", "RightHand"}};
    for (auto& [c, p] : pc) parent[idx(c)] = idx(p);
  }
  for (int j = 0; j < nj; ++j)
    if (parent[j] >= j) throw Error("procedural body: joint order");
  // tails
  for (int j = nj - 1; j >= 0; --j) {
    if (T[j] != Vec3::Zero() && (T[j] - J[j]).norm() > 0) continue;
    for (int c = 0; c < nj; ++c)
      if (parent[c] == j && (J[c] - J[j]).norm() > 1e-9) { T[j] = J[c]; break; }
  }
  T[idx("Hips")] = J[idx("LowerBack")];
  T[idx("LHipJoint")] = J[idx("LeftUpLeg")];
  T[idx("RHipJoint")] = J[idx("RightUpLeg")];

  // Parts (capsules).
  std::vector<Part> parts;
  auto add = [&](const char* bone, Vec3 a, Vec3 b, double ra, double rb, double flat = 1.0) {
    parts.push_back({idx(bone), a, b, ra * girth, rb * girth, flat});
  };
  const double z = k;
  add("Hips", Vec3(-0.085 * k * hip, 0, -0.03 * z), Vec3(0.085 * k * hip, 0, -0.03 * z), 0.11, 0.11, 0.85);
  add("LowerBack", Vec3(0, 0, 0.03 * z), Vec3(0, 0, 0.16 * z), 0.12, 0.12, 0.7);
  add("Spine", Vec3(0, 0, 0.16 * z), Vec3(0, 0, 0.30 * z), 0.125, 0.14 + 0.01 * (s.gender - 0.5), 0.7);
  add("Spine1", Vec3(0, 0, 0.30 * z), Vec3(0, 0, 0.44 * z), 0.14, 0.12 * shoulder, 0.7);
  add("Neck", J[idx("Neck")] - Vec3(0, 0, 0.03 * z), J[idx("Neck1")], 0.055, 0.05);
  add("Neck1", J[idx("Neck1")], J[idx("Head")], 0.05, 0.05);
  add("Head", J[idx("Head")] + Vec3(0, -0.01 * z, 0.01 * z), T[idx("Head")] - Vec3(0, 0.01 * z, 0), 0.085 / girth * k,
      0.09 / girth * k, 1.1);
  for (int side = 0; side < 2; ++side) {
    const std::string L = side == 0 ? "Left" : "Right";
    auto P = [&](const std::string& n) { return J[idx(n.c_str())]; };
    auto Tl = [&](const std::string& n) { return T[idx(n.c_str())]; };
    add((L + "Shoulder").c_str(), P(L + "Shoulder"), P(L + "Arm"), 0.05, 0.055);
    add((L + "Arm").c_str(), P(L + "Arm"), P(L + "ForeArm"), 0.048, 0.04);
    add((L + "ForeArm").c_str(), P(L + "ForeArm"), P(L + "Hand"), 0.038, 0.028);
    add((L + "Hand").c_str(), P(L + "Hand"), P(L + "FingerBase"), 0.03, 0.035, 0.45);
    add((L + "FingerBase").c_str(), P(L + "FingerBase"), P(L + "HandFinger1"), 0.033, 0.03, 0.4);
    add((L + "HandFinger1").c_str(), P(L + "HandFinger1"), Tl(L + "HandFinger1"), 0.028, 0.02, 0.4);
    const char* th = side == 0 ? "LThumb" : "RThumb";
    add(th, J[idx(th)], T[idx(th)], 0.014, 0.011);
    add((L + "UpLeg").c_str(), P(L + "UpLeg"), P(L + "Leg"), 0.085, 0.055);
    add((L + "Leg").c_str(), P(L + "Leg"), P(L + "Foot"), 0.052, 0.037);
    add((L + "Foot").c_str(), P(L + "Foot") + Vec3(0, 0.04 * z, -0.01 * z), P(L + "ToeBase"), 0.035, 0.033, 1.0);
    add((L + "ToeBase").c_str(), P(L + "ToeBase"), Tl(L + "ToeBase"), 0.03, 0.022, 1.0);
  }

  // Mesh.
  auto b = std::make_shared<BodyInstance>();
  b->kind = BodyKind::Procedural;
  b->shape = s;
  const int nu = options_.segments_around, nc = options_.cap_rings, nb = options_.body_rings;
  std::vector<int> vertex_part;
  for (size_t pi = 0; pi < parts.size(); ++pi) {
    const Part& P = parts[pi];
    Vec3 ax = P.b - P.a;
    const double L = ax.norm();
    ax = L > 0 ? Vec3(ax / L) : Vec3(0, 0, 1);
    // Cross-section frame: e2 = the world direction closest to Y (depth), e1 = e2 x ax.
    Vec3 ref = std::abs(ax.y()) < 0.9 ? Vec3(0, 1, 0) : Vec3(0, 0, 1);
    Vec3 e2 = (ref - ref.dot(ax) * ax).normalized();
    Vec3 e1 = e2.cross(ax);
    // Rings: (axial position, radius) from pole a to pole b.
    std::vector<std::pair<double, double>> rings;
    for (int i = 1; i <= nc; ++i) {
      double phi = 0.5 * kPi * i / nc;  // 0 at the pole
      rings.push_back({-P.ra * std::cos(phi), P.ra * std::sin(phi)});
    }
    for (int i = 1; i < nb; ++i) {
      double t = double(i) / nb;
      rings.push_back({t * L, P.ra + t * (P.rb - P.ra)});
    }
    for (int i = nc; i >= 1; --i) {
      double phi = 0.5 * kPi * i / nc;
      rings.push_back({L + P.rb * std::cos(phi), P.rb * std::sin(phi)});
    }
    const int base = int(b->rest_vertices.size());
    auto emit = [&](const Vec3& p) {
      b->rest_vertices.push_back(p.cast<float>());
      vertex_part.push_back(int(pi));
    };
    emit(P.a - P.ra * ax);
    for (auto& [a, r] : rings)
      for (int u = 0; u < nu; ++u) {
        double th = 2 * kPi * u / nu;
        emit(P.a + a * ax + r * std::cos(th) * e1 + r * P.flat * std::sin(th) * e2);
      }
    emit(P.b + P.rb * ax);
    const int nr = int(rings.size());
    const int pole_b = base + 1 + nr * nu;
    auto ring_v = [&](int r, int u) { return base + 1 + r * nu + (u % nu); };
    // Orientation: e1 x e2 = ax; with u increasing counter-clockwise about
    // ax, outward faces are (lower u, upper u+1, upper u) etc.
    for (int u = 0; u < nu; ++u) b->triangles.push_back({base, ring_v(0, u + 1), ring_v(0, u)});
    for (int r = 0; r + 1 < nr; ++r)
      for (int u = 0; u < nu; ++u) {
        b->triangles.push_back({ring_v(r, u), ring_v(r, u + 1), ring_v(r + 1, u + 1)});
        b->triangles.push_back({ring_v(r, u), ring_v(r + 1, u + 1), ring_v(r + 1, u)});
      }
    for (int u = 0; u < nu; ++u) b->triangles.push_back({pole_b, ring_v(nr - 1, u), ring_v(nr - 1, u + 1)});
  }

  // Weights: distance to the bone segments of the part's bone, its parent and
  // its children (smooth 1/d^4 falloff), top 4.
  const size_t nv = b->rest_vertices.size();
  b->weights.joints.resize(nv);
  b->weights.weights.resize(nv);
  for (size_t i = 0; i < nv; ++i) {
    const Part& P = parts[vertex_part[i]];
    const Vec3 x = b->rest_vertices[i].cast<double>();
    std::vector<std::pair<float, int>> cand;
    auto consider = [&](int j) {
      if (j < 0 || (T[j] - J[j]).norm() < 1e-9) return;
      double d = seg_dist(x, J[j], T[j]);
      double own = seg_dist(x, P.a, P.b);
      (void)own;
      double r = 0.5 * (P.ra + P.rb);
      double w = 1.0 / std::pow(d * d + 0.04 * r * r, 2.0);
      cand.push_back({float(w), j});
    };
    consider(P.bone);
    consider(parent[P.bone]);
    for (int c = 0; c < nj; ++c)
      if (parent[c] == P.bone) consider(c);
    std::sort(cand.begin(), cand.end(), [](auto& a, auto& c) { return a.first > c.first; });
    b->weights.joints[i].fill(0);
    b->weights.weights[i].fill(0.f);
    float sum = 0;
    const int n = std::min<int>(int(cand.size()), SkinWeights::kMaxInfluences);
    for (int kk = 0; kk < n; ++kk) sum += cand[kk].first;
    for (int kk = 0; kk < n; ++kk) {
      float w = cand[kk].first / sum;
      if (w < 0.01f) continue;
      b->weights.joints[i][kk] = static_cast<std::uint16_t>(cand[kk].second);
      b->weights.weights[i][kk] = w;
    }
  }

  // Floor at z = 0.
  float zmin = 1e30f;
  for (auto& v : b->rest_vertices) zmin = std::min(zmin, v.z());
  float zmax = -1e30f;
  for (auto& v : b->rest_vertices) zmax = std::max(zmax, v.z());
  // Exact stature: scale about the floor point so that the top is at H.
  const float sc = float(H / (zmax - zmin));
  for (auto& v : b->rest_vertices) v.z() -= zmin, v *= sc;
  const Vec3 lift(0, 0, zmin);
  b->rest_joints.resize(nj);
  b->rest_tails.resize(nj);
  for (int j = 0; j < nj; ++j) b->rest_joints[j] = (J[j] - lift) * sc, b->rest_tails[j] = (T[j] - lift) * sc;
  for (int j = 0; j < nj; ++j)
    b->skeleton.add_joint(names[j], parent[j],
                          parent[j] < 0 ? b->rest_joints[j] : Vec3(b->rest_joints[j] - b->rest_joints[parent[j]]));
  for (int j = 0; j < nj; ++j)
    if (b->skeleton.children(j).empty()) b->skeleton.set_end_site(j, b->rest_tails[j] - b->rest_joints[j]);
  detail::finish_instance(*b);
  return b;
}

}  // namespace omc
