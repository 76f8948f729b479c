// Marker attachment: placement on both bodies for cmu41 and sfu53 (segments,
// symmetry, skin offset, anatomical distances), skinning, jitter, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <string>

#include "openmocap/body/marker_attachment.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/rotation.hpp"
#include "test_data.hpp"

using namespace omc;

namespace {

struct Case {
  BodyKind kind;
  std::string layout;
};

std::string case_name(const testing::TestParamInfo<Case>& info) {
  return std::string(info.param.kind == BodyKind::MakeHuman ? "MakeHuman" : "Procedural") + "_" + info.param.layout;
}

// One body per kind for the whole test binary (MakeHuman takes a moment).
std::shared_ptr<const BodyInstance> body_of(BodyKind kind) {
  static std::map<BodyKind, std::shared_ptr<const BodyInstance>> cache;
  auto& b = cache[kind];
  if (!b) {
    BodyOptions options;
    if (kind == BodyKind::MakeHuman) options.makehuman_dir = test::data_path("body/makehuman");
    b = make_body(kind, options)->build();
  }
  return b;
}

bool available(BodyKind kind) {
  return kind == BodyKind::Procedural || (test::have_data() && makehuman_available(test::data_path("body/makehuman")));
}

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

double distance_to_mesh(const BodyInstance& body, const Vec3& p) {
  double best = 1e30;
  for (const auto& t : body.triangles) {
    const Vec3 a = body.rest_vertices[t[0]].cast<double>(), b = body.rest_vertices[t[1]].cast<double>(),
               c = body.rest_vertices[t[2]].cast<double>();
    // cheap reject
    const double r = std::max({(a - b).norm(), (a - c).norm()});
    if ((p - a).norm() - r > best) continue;
    best = std::min(best, (closest_on_triangle(p, a, b, c) - p).norm());
  }
  return best;
}

class MarkerAttachment : public testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    if (!available(GetParam().kind)) GTEST_SKIP() << "MakeHuman assets not found under " << test::data_dir();
    body = body_of(GetParam().kind);
    layout = std::make_unique<MarkerLayout>(MarkerLayout::builtin(GetParam().layout));
    markers = attach_markers(*body, *layout);
    ASSERT_EQ(int(markers.size()), layout->size());
  }
  int joint(const char* n) const { return body->skeleton.index_of(n); }
  const Vec3& J(const char* n) const { return body->rest_joints[joint(n)]; }
  const AttachedMarker* marker(const char* n) const {
    auto i = layout->find(n);
    return i ? &markers[*i] : nullptr;
  }
  double dist(const char* m, const char* j) const { return (marker(m)->rest_position - J(j)).norm(); }
  // s = body height / 1.75 m: the distances below are for a 1.75 m body.
  double s() const { return body->height() / 1.75; }

  std::shared_ptr<const BodyInstance> body;
  std::unique_ptr<MarkerLayout> layout;
  std::vector<AttachedMarker> markers;
};

TEST_P(MarkerAttachment, DominantJointIsOneOfTheSegments) {
  for (int i = 0; i < layout->size(); ++i) {
    const auto& spec = layout->marker(i);
    const auto& m = markers[i];
    EXPECT_EQ(m.name, spec.name);
    const std::string bj = body->skeleton.name(m.dominant_joint);
    const std::string tj = body->skeleton.name(body->triangle_dominant_joint[m.point.triangle]);
    EXPECT_EQ(m.dominant_joint, int(m.binding.joints[0]));
    const bool ok = std::find(spec.segments.begin(), spec.segments.end(), bj) != spec.segments.end() ||
                    std::find(spec.segments.begin(), spec.segments.end(), tj) != spec.segments.end();
    EXPECT_TRUE(ok) << spec.name << " rides on " << bj << " (triangle: " << tj << ") at " << m.rest_position.transpose()
                    << " tri " << m.point.triangle << " dom " << m.dominant_joint << " w " << m.binding.weights[0];
    float sum = 0;
    for (int k = 0; k < m.binding.count; ++k) sum += m.binding.weights[k];
    EXPECT_NEAR(sum, 1.f, 1e-5f) << spec.name;
    EXPECT_NEAR((m.rest_position - rest_point(*body, m.point)).norm(), 0.0, 1e-9) << spec.name;
  }
}

TEST_P(MarkerAttachment, LeftRightSymmetric) {
  for (int i = 0; i < layout->size(); ++i) {
    const auto& spec = layout->marker(i);
    const Vec3& p = markers[i].rest_position;
    if (spec.mirror.empty()) {
      if (spec.name == "RBAC") EXPECT_LT(p.x(), -0.04) << "RBAC sits on the right";
      else EXPECT_LT(std::abs(p.x()), 0.01) << spec.name << " is on the midline";
      continue;
    }
    const Vec3 q = markers[layout->mirror_index(i)].rest_position;
    EXPECT_LT((Vec3(-q.x(), q.y(), q.z()) - p).norm(), 0.015) << spec.name << " vs " << spec.mirror;
  }
}

TEST_P(MarkerAttachment, MarkersSitJustOffTheSkin) {
  const double offset = MarkerAttachmentOptions{}.normal_offset;
  for (const auto& m : markers) {
    const double d = distance_to_mesh(*body, m.rest_position);
    EXPECT_GE(d, 0.005) << m.name;
    EXPECT_LE(d, 0.02) << m.name;
    EXPECT_NEAR(d, offset, 0.003) << m.name;
    EXPECT_NEAR(m.point.normal_offset, offset, 1e-7) << m.name;
  }
}

TEST_P(MarkerAttachment, AnatomicalDistancesAndSides) {
  const double k = s();
  auto in = [&](const char* m, const char* j, double lo_cm, double hi_cm) {
    if (!marker(m)) return;
    const double d = dist(m, j) * 100 / k;
    EXPECT_GE(d, lo_cm) << m << " to " << j;
    EXPECT_LE(d, hi_cm) << m << " to " << j;
  };
  for (const char* side : {"L", "R"}) {
    const bool L = side[0] == 'L';
    auto mk = [&](const char* m) { static thread_local std::string s; s = std::string(side) + m; return s.c_str(); };
    auto jn = [&](const char* j) {
      static thread_local std::string s;
      s = std::string(L ? "Left" : "Right") + j;
      return s.c_str();
    };
    std::string fhd = mk("FHD"), bhd = mk("BHD"), ank = mk("ANK"), kne = mk("KNE"), wra = mk("WRA"), wrb = mk("WRB"),
                sho = mk("SHO"), fwt = mk("FWT"), bwt = mk("BWT"), elb = mk("ELB"), hee = mk("HEE"), hel = mk("HEL"),
                toe = mk("TOE"), owr = mk("OWR"), iwr = mk("IWR"), fin = mk("FIN"), thi = mk("THI"), shn = mk("SHN");
    std::string foot = jn("Foot"), leg = jn("Leg"), hand = jn("Hand"), arm = jn("Arm"), fore = jn("ForeArm"),
                toeb = jn("ToeBase"), upleg = jn("UpLeg"), fbase = jn("FingerBase");
    in(fhd.c_str(), "Head", 5, 17);
    in(bhd.c_str(), "Head", 5, 17);
    in(ank.c_str(), foot.c_str(), 2, 8);
    in(kne.c_str(), leg.c_str(), 3, 10);
    in(wra.c_str(), hand.c_str(), 1, 6);
    in(wrb.c_str(), hand.c_str(), 1, 6);
    in(owr.c_str(), hand.c_str(), 1, 7);
    in(iwr.c_str(), hand.c_str(), 1, 7);
    in(sho.c_str(), arm.c_str(), 2, 12);
    in(elb.c_str(), fore.c_str(), 2, 8);
    in(fwt.c_str(), "Hips", 5, 20);
    in(bwt.c_str(), "Hips", 5, 20);
    in(hee.c_str(), foot.c_str(), 3, 12);
    in(hel.c_str(), foot.c_str(), 3, 12);
    in(toe.c_str(), toeb.c_str(), 0, 6);
    in(fin.c_str(), fbase.c_str(), 1, 8);
    in(thi.c_str(), upleg.c_str(), 15, 40);
    in(shn.c_str(), leg.c_str(), 10, 30);
    // Sides: left markers on +X (the head markers only a few cm off the midline).
    const double sx = L ? 1 : -1;
    for (const std::string& n : {fhd, bhd, ank, kne, sho, fwt, bwt, elb, toe, thi, shn})
      if (marker(n.c_str())) { EXPECT_GT(sx * marker(n.c_str())->rest_position.x(), 0.02) << n; }
    // Front / back (-Y front).
    if (marker(fhd.c_str())) { EXPECT_LT(marker(fhd.c_str())->rest_position.y(), J("Head").y() - 0.04) << fhd; }
    if (marker(bhd.c_str())) { EXPECT_GT(marker(bhd.c_str())->rest_position.y(), J("Head").y() + 0.03) << bhd; }
    if (marker(fwt.c_str())) { EXPECT_LT(marker(fwt.c_str())->rest_position.y(), J("Hips").y() - 0.04) << fwt; }
    if (marker(bwt.c_str())) { EXPECT_GT(marker(bwt.c_str())->rest_position.y(), J("Hips").y() + 0.03) << bwt; }
    if (marker(toe.c_str())) { EXPECT_LT(marker(toe.c_str())->rest_position.y(), J(foot.c_str()).y() - 0.05) << toe; }
    for (const std::string& n : {hee, hel})
      if (marker(n.c_str())) { EXPECT_GT(marker(n.c_str())->rest_position.y(), J(foot.c_str()).y() + 0.02) << n; }
    if (marker(elb.c_str())) { EXPECT_GT(marker(elb.c_str())->rest_position.y(), J(fore.c_str()).y()) << elb << " (olecranon, behind)"; }
    // Heights.
    if (marker(sho.c_str())) { EXPECT_GT(marker(sho.c_str())->rest_position.z(), J(arm.c_str()).z()) << sho; }
    if (marker(kne.c_str())) { EXPECT_NEAR(marker(kne.c_str())->rest_position.z(), J(leg.c_str()).z(), 0.04) << kne; }
    if (marker(ank.c_str())) { EXPECT_NEAR(marker(ank.c_str())->rest_position.z(), J(foot.c_str()).z(), 0.04) << ank; }
  }
  in("C7", "Neck", 2, 10);
  in("T10", "Spine", 3, 15);
  in("STRN", "Spine", 5, 20);
  in("CLAV", "Neck", 3, 12);
  in("ARIEL", "Head", 8, 20);
  EXPECT_LT(marker("STRN")->rest_position.y(), J("Spine").y() - 0.05) << "STRN in front";
  EXPECT_GT(marker("T10")->rest_position.y(), J("Spine").y() + 0.03) << "T10 behind";
  EXPECT_GT(marker("C7")->rest_position.y(), J("Neck").y() + 0.02) << "C7 behind";
  EXPECT_LT(marker("CLAV")->rest_position.y(), J("Spine1").y() - 0.05) << "CLAV in front";
  EXPECT_GT(marker("CLAV")->rest_position.z(), marker("STRN")->rest_position.z() + 0.1) << "CLAV above STRN";
  EXPECT_GT(marker("C7")->rest_position.z(), marker("T10")->rest_position.z() + 0.15) << "C7 above T10";
  if (marker("RBAC")) {
    EXPECT_GT(marker("RBAC")->rest_position.y(), J("Spine1").y() + 0.03) << "RBAC behind";
  }
  if (marker("ARIEL")) { EXPECT_GT(marker("ARIEL")->rest_position.z(), body->height() - 0.03) << "ARIEL on top"; }
}

TEST_P(MarkerAttachment, MarkersFollowThePose) {
  // Bend the left elbow 90 degrees (forearm from +X to -Y, forward) and lift
  // the right arm; skin the markers.
  const Skeleton& sk = body->skeleton;
  std::vector<Quat> local(sk.size(), Quat::Identity());
  local[joint("LeftForeArm")] = Quat(Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitZ()));
  local[joint("RightArm")] = Quat(Eigen::AngleAxisd(-M_PI / 4, Vec3::UnitY()));
  Pose pose;
  forward_kinematics(sk, local, body->rest_joints[0], pose);
  SkinWorkspace ws;
  compute_skinning_matrices(*body, pose, ws);
  std::vector<Vec3> out;
  skin_markers(markers, ws, out);
  ASSERT_EQ(out.size(), markers.size());

  const Quat R = pose.rotations[joint("LeftForeArm")];
  const Vec3 elbow = pose.positions[joint("LeftForeArm")];
  for (const char* n : {"LFRM", "LOWR", "LIWR", "LWRA", "LWRB", "LWRE"}) {
    if (!marker(n)) continue;
    const int i = *layout->find(n);
    // Rigidly with the forearm (blending with the hand costs a few mm).
    const Vec3 rigid = R * (markers[i].rest_position - J("LeftForeArm")) + elbow;
    EXPECT_LT((out[i] - rigid).norm(), 0.02) << n;
    EXPECT_GT((out[i] - markers[i].rest_position).norm(), 0.1) << n << " moved with the forearm";
  }
  for (int i = 0; i < layout->size(); ++i) {
    // Brute-force LBS from the triangle corners' own weights.
    const auto& m = markers[i];
    const auto& tri = body->triangles[m.point.triangle];
    std::map<int, double> w;
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < SkinWeights::kMaxInfluences; ++k)
        w[body->weights.joints[tri[c]][k]] += m.point.barycentric[c] * body->weights.weights[tri[c]][k];
    double sum = 0;
    for (auto& [j, x] : w) sum += x;
    Vec3 expect = Vec3::Zero();
    for (auto& [j, x] : w) {
      const Mat3 Rj = pose.rotations[j].toRotationMatrix();
      expect += x / sum * (Rj * (m.rest_position - body->rest_joints[j]) + pose.positions[j]);
    }
    EXPECT_LT((out[i] - expect).norm(), 2e-4) << m.name;
    // And close to the interpolated skinned surface (LBS is not linear in the corners' rest positions,
    // but nearly so on a small triangle).
    if (layout->marker(i).name == "LFHD" || layout->marker(i).name == "LKNE" || layout->marker(i).name == "STRN") {
      EXPECT_LT((out[i] - m.rest_position).norm(), 1e-5) << m.name << " does not move";
    }
  }
}

TEST_P(MarkerAttachment, JitterMovesMarkersAlongTheSkinReproducibly) {
  MarkerAttachmentOptions o;
  o.jitter_m = 0.01;
  o.seed = 7;
  const auto a = attach_markers(*body, *layout, o);
  const auto b = attach_markers(*body, *layout, o);
  o.seed = 8;
  const auto c = attach_markers(*body, *layout, o);
  double mean = 0, diff_seed = 0;
  int moved = 0;
  for (size_t i = 0; i < markers.size(); ++i) {
    EXPECT_EQ(a[i].point.triangle, b[i].point.triangle) << a[i].name;
    EXPECT_EQ(a[i].rest_position, b[i].rest_position) << a[i].name;
    const double d = (a[i].rest_position - markers[i].rest_position).norm();
    mean += d / markers.size();
    moved += d > 1e-4;
    diff_seed += (a[i].rest_position - c[i].rest_position).norm() / markers.size();
    EXPECT_LT(d, 0.06) << a[i].name;
    // In a concave crease (toes) another part of the skin may come a little closer.
    const double dm = distance_to_mesh(*body, a[i].rest_position);
    EXPECT_GT(dm, 0.004) << a[i].name;
    EXPECT_LT(dm, 0.012) << a[i].name;
  }
  // A 2-D Gaussian step of sigma 1 cm has a mean length of 1.25 cm.
  EXPECT_GT(mean, 0.007);
  EXPECT_LT(mean, 0.02);
  EXPECT_GT(moved, int(markers.size()) * 9 / 10);
  EXPECT_GT(diff_seed, 0.005);
  std::printf("%s: jitter 1 cm -> mean displacement %.2f cm\n", layout->name().c_str(), mean * 100);
}

INSTANTIATE_TEST_SUITE_P(Bodies, MarkerAttachment,
                         testing::Values(Case{BodyKind::Procedural, "cmu41"}, Case{BodyKind::Procedural, "sfu53"},
                                         Case{BodyKind::MakeHuman, "cmu41"}, Case{BodyKind::MakeHuman, "sfu53"}),
                         case_name);

std::filesystem::path write_layout(const std::string& tag, const std::string& marker_json) {
  auto dir = test::temp_dir(tag);
  auto path = dir / "bad.json";
  // Two valid markers beside the one under test (a layout needs three reference markers).
  std::ofstream(path) << R"({"name": "badlayout", "reference_markers": ["OKA", "OKB", "OKC"], "markers": [)"
                      << R"({"name": "OKA", "at": "Head", "dir": [0, -1, 0], "segments": ["Head"]},)"
                      << R"({"name": "OKB", "at": "Head", "dir": [0, 1, 0], "segments": ["Head"]},)"
                      << R"({"name": "OKC", "at": "Head", "dir": [0, 0, 1], "segments": ["Head"]},)" << marker_json
                      << "]}";
  return path;
}

TEST(MarkerAttachmentErrors, UnknownJointNamesLayoutMarkerAndJoint) {
  auto body = body_of(BodyKind::Procedural);
  auto layout = MarkerLayout::load(write_layout(
      "attach_bad_joint", R"({"name": "XHD", "at": "Head", "toward": "NoSuchJoint", "t": 0.5, "dir": [0, 0, 1], "segments": ["Head"]})"));
  try {
    attach_markers(*body, layout);
    FAIL() << "expected omc::Error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("badlayout"), std::string::npos) << w;
    EXPECT_NE(w.find("XHD"), std::string::npos) << w;
    EXPECT_NE(w.find("NoSuchJoint"), std::string::npos) << w;
  }
}

TEST(MarkerAttachmentErrors, RayMissingTheBodyNamesTheMarker) {
  auto body = body_of(BodyKind::Procedural);
  auto layout = MarkerLayout::load(write_layout(
      "attach_miss", R"({"name": "SKY", "at": "Head", "shift": [0, 0, 1.0], "dir": [0, 0, 1], "segments": ["Head"]})"));
  try {
    attach_markers(*body, layout);
    FAIL() << "expected omc::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("SKY"), std::string::npos) << e.what();
  }
}

TEST(MarkerAttachmentErrors, MarkerRayIsTheDocumentedAnchor) {
  auto body = body_of(BodyKind::Procedural);
  auto layout = MarkerLayout::builtin("cmu41");
  const int i = *layout.find("T10");
  const auto& lm = layout.marker(i).landmark;
  const MarkerRay ray = marker_ray(*body, layout, i);
  const Vec3 a = body->rest_joints[body->skeleton.index_of(lm.at)], b = body->rest_joints[body->skeleton.index_of(lm.toward)];
  EXPECT_LT((ray.origin - (a + lm.t * (b - a) + lm.shift * body->height() / 1.75)).norm(), 1e-12);
  EXPECT_NEAR(ray.dir.norm(), 1.0, 1e-12);
}

}  // namespace
