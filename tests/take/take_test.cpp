// Take module: units / up detection on a synthetic take rotated to Y up and
// scaled to mm; the QA report on a synthetic take with an injected spike, a
// swap and a gap (it must find exactly those); BVH, glTF and filled C3D
// exports read back; real takes (HDM05, 01_01, SFU) through run_take.
#include <gtest/gtest.h>
// The same configuration as src/take/exports.cpp (which holds the implementation).
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/io/bvh.hpp"
#include "openmocap/io/c3d.hpp"
#include "openmocap/io/c3d_writer.hpp"
#include "openmocap/io/trc.hpp"
#include "openmocap/markers/label_map.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/take/exports.hpp"
#include "openmocap/take/qa_report.hpp"
#include "openmocap/take/take_frame.hpp"
#include "openmocap/take/take_pipeline.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

const SolverModel& model() {
  static const SolverModel m = SolverModel::load(default_model_dir());
  return m;
}

// A synthetic subject: the model's rest skeleton, a walking-ish motion
// (root moving along +Y, every joint swinging), cmu41 markers rigidly on
// the joints of their layout landmarks.
struct Synthetic {
  Skeleton skeleton;
  Motion motion;
  Take take;
  TakeSolution solution;
};

Synthetic synthetic(int F) {
  Synthetic x;
  const auto& c = model().config();
  const auto rest = model_rest_joints(model());
  const int J = c.num_joints(), K = c.num_markers();
  for (int j = 0; j < J; ++j)
    x.skeleton.add_joint(c.joint_names[j], c.parents[j], c.parents[j] < 0 ? Vec3::Zero() : Vec3(rest[j] - rest[c.parents[j]]));
  x.motion = Motion::identity(F, J, 120.0);
  for (int f = 0; f < F; ++f) {
    x.motion.root_positions[f] = Vec3(0.1, 0.01 * f, 1.0);
    for (int j = 0; j < J; ++j)
      x.motion.rotation(f, j) = Quat(Eigen::AngleAxisd(0.3 * std::sin(0.05 * f + j), Vec3(std::sin(j), std::cos(j), 0.5).normalized()));
  }
  const MarkerLayout layout = MarkerLayout::builtin(c.layout);
  x.take.source = "synthetic";
  x.take.format = "npz";
  x.take.fps = 120;
  x.take.frames = F;
  x.take.markers = K;
  x.take.labels = map_labels(c.marker_names, c.marker_names);
  x.take.input_labels = c.marker_names;
  x.take.positions.resize(static_cast<size_t>(F) * K);
  x.take.visible.assign(static_cast<size_t>(F) * K, 1);
  auto& s = x.solution;
  s.frames = F;
  s.markers = K;
  s.joints = J;
  s.fps = 120;
  s.joint_positions.resize(static_cast<size_t>(F) * J);
  s.joint_rotations.resize(static_cast<size_t>(F) * J);
  s.marker_positions.resize(static_cast<size_t>(F) * K);
  s.valid.assign(F, 1);
  s.num_visible.assign(F, K);
  for (int f = 0; f < F; ++f) {
    const Pose p = forward_kinematics(x.skeleton, x.motion, f);
    for (int j = 0; j < J; ++j) {
      s.joint_positions[static_cast<size_t>(f) * J + j] = p.positions[j];
      s.joint_rotations[static_cast<size_t>(f) * J + j] = p.rotations[j];
    }
    for (int k = 0; k < K; ++k) {
      const auto& lm = layout.marker(*layout.find(c.marker_names[k])).landmark;
      const int j = x.skeleton.index_of(lm.at);
      const Vec3 off = 0.06 * lm.dir + lm.shift;
      const Vec3 m = p.positions[j] + p.rotations[j] * off;
      s.marker_positions[static_cast<size_t>(f) * K + k] = m;
      x.take.positions[static_cast<size_t>(f) * K + k] = m.cast<float>();
    }
  }
  return x;
}

int marker(const std::string& n) {
  const auto& names = model().config().marker_names;
  return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin());
}

TEST(TakeFrame, DetectsYUpMillimetres) {
  Synthetic x = synthetic(60);
  const std::vector<Vec3f> truth = x.take.positions;
  const Mat3 to_z = rotation_to_z_up("y");
  // The file: Y up, in mm, but claiming metres.
  for (auto& p : x.take.positions) p = (to_z.transpose().cast<float>() * p) * 1000.0f;
  x.take.units = "m";
  const auto& c = model().config();
  TakeFrameReport r = normalise_take_frame(x.take, c.marker_names, c.layout);
  EXPECT_EQ(r.up, "y") << r.up_reason;
  EXPECT_EQ(r.units, "mm") << r.units_reason;
  EXPECT_DOUBLE_EQ(r.scale, 0.001);
  EXPECT_GT(r.extent_m, 1.0);
  EXPECT_LT(r.extent_m, 2.5);
  EXPECT_GE(r.warnings.size(), 2u);  // rescaled and rotated, both said
  for (size_t i = 0; i < truth.size(); ++i) ASSERT_LT((x.take.positions[i] - truth[i]).norm(), 1e-5f) << i;
  // Already Z-up metres: untouched.
  Synthetic y = synthetic(30);
  const auto before = y.take.positions;
  r = normalise_take_frame(y.take, c.marker_names, c.layout);
  EXPECT_EQ(r.up, "z");
  EXPECT_EQ(r.scale, 1.0);
  EXPECT_EQ(y.take.positions, before);
  // -X up, numbers in cm in a file that says mm (the reader made them 10x too
  // small); overrides win over detection.
  Synthetic z = synthetic(30);
  for (auto& p : z.take.positions) p = (rotation_to_z_up("-x").transpose().cast<float>() * p) * 0.1f;
  z.take.units = "mm";
  r = normalise_take_frame(z.take, c.marker_names, c.layout);
  EXPECT_EQ(r.up, "-x");
  EXPECT_EQ(r.units, "cm");
  for (size_t i = 0; i < z.take.positions.size(); ++i) ASSERT_LT((z.take.positions[i] - before[i]).norm(), 1e-4f) << i;
  Synthetic w = synthetic(30);
  TakeFrameOptions o;
  o.units = "cm";
  o.up = "x";
  r = normalise_take_frame(w.take, c.marker_names, c.layout, o);
  EXPECT_EQ(r.up, "x");
  EXPECT_DOUBLE_EQ(r.scale, 0.01);  // the take says m: the numbers are cm
  // Every rotation is proper and takes its axis to +Z.
  for (const char* a : {"x", "y", "z", "-x", "-y", "-z"}) {
    const Mat3 R = rotation_to_z_up(a);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12) << a;
    Vec3 u = Vec3::Zero();
    u[a[0] == '-' ? a[1] - 'x' : a[0] - 'x'] = a[0] == '-' ? -1 : 1;
    EXPECT_TRUE((R * u).isApprox(Vec3::UnitZ())) << a;
  }
  TakeFrameOptions bad;
  bad.units = "furlong";
  EXPECT_THROW(normalise_take_frame(w.take, c.marker_names, c.layout, bad), Error);
  bad.units = "auto";
  bad.up = "w";
  EXPECT_THROW(normalise_take_frame(w.take, c.marker_names, c.layout, bad), Error);
}

TEST(TakeFrame, SliceKeepsFrames) {
  Synthetic x = synthetic(50);
  const auto p = x.take.positions;
  const int K = x.take.markers;
  slice_take(x.take, 10, 15);
  EXPECT_EQ(x.take.frames, 15);
  EXPECT_EQ(x.take.positions.size(), 15u * K);
  EXPECT_EQ(x.take.positions[0], p[10 * K]);
  slice_take(x.take, 5, -1);
  EXPECT_EQ(x.take.frames, 10);
  EXPECT_THROW(slice_take(x.take, 10, 1), Error);
}

// The QA report finds exactly the injected spike, swap and gap.
void check_qa(const std::string& reconstruction, const std::string& layout) {
  const int F = 120;
  Synthetic x = synthetic(F);
  Take& t = x.take;
  const int K = t.markers;
  const int spike = marker("LFIN"), a = marker("LKNE"), b = marker("RKNE"), gap = marker("LWRA");
  for (int f = 20; f <= 24; ++f) t.positions[static_cast<size_t>(f) * K + spike] += Vec3f(0.0f, 0.0f, 0.15f);
  for (int f = 40; f <= 44; ++f)
    std::swap(t.positions[static_cast<size_t>(f) * K + a], t.positions[static_cast<size_t>(f) * K + b]);
  for (int f = 60; f <= 79; ++f) {
    t.visible[static_cast<size_t>(f) * K + gap] = 0;
    t.positions[static_cast<size_t>(f) * K + gap] = Vec3f::Constant(NAN);
  }
  // Frame 100: not solved, so its gap is not filled.
  t.visible[static_cast<size_t>(100) * K + gap] = 0;
  x.solution.valid[100] = 0;
  const auto& c = model().config();
  QaOptions o;
  o.reconstruction = reconstruction;
  o.layout = layout;
  const Json r = qa_report(t, x.solution, c.marker_names, c.joint_names, c.parents, o);
  // Spikes: only LFIN, frames 20-24.
  for (int k = 0; k < K; ++k) {
    const Json& m = r["markers"][k];
    if (k == spike) {
      ASSERT_EQ(m["spikes"].size(), 1u) << m.dump();
      EXPECT_EQ(m["spikes"][0]["first"], 20);
      EXPECT_EQ(m["spikes"][0]["last"], 24);
      EXPECT_NEAR(m["spikes"][0]["max_m"].get<double>(), 0.15, 0.01);
    } else {
      EXPECT_TRUE(m["spikes"].empty()) << m["name"] << " " << m["spikes"].dump();
    }
  }
  ASSERT_EQ(r["swaps"].size(), 1u) << r["swaps"].dump();
  EXPECT_EQ(r["swaps"][0]["a"], "LKNE");
  EXPECT_EQ(r["swaps"][0]["b"], "RKNE");
  EXPECT_EQ(r["swaps"][0]["first"], 40);
  EXPECT_EQ(r["swaps"][0]["last"], 44);
  EXPECT_EQ(r["summary"]["spike_ranges"], 1);
  EXPECT_EQ(r["summary"]["swap_ranges"], 1);
  // Gaps: LWRA 20 + 1 frames missing, longest 20, filled 60-79 only.
  for (int k = 0; k < K; ++k) {
    const Json& m = r["markers"][k];
    if (k == gap) {
      EXPECT_EQ(m["gap_frames"], 21);
      EXPECT_EQ(m["gaps"], 2);
      EXPECT_EQ(m["longest_gap_frames"], 20);
      EXPECT_NEAR(m["longest_gap_s"].get<double>(), 20.0 / 120.0, 1e-6);
      EXPECT_NEAR(m["gap_percent"].get<double>(), 100.0 * 21 / F, 1e-4);
      EXPECT_EQ(m["filled"], 20);
      ASSERT_EQ(m["filled_ranges"].size(), 1u);
      EXPECT_EQ(m["filled_ranges"][0]["first"], 60);
      EXPECT_EQ(m["filled_ranges"][0]["last"], 79);
    } else {
      EXPECT_EQ(m["gap_frames"], 0) << m["name"];
      EXPECT_EQ(m["filled"], 0) << m["name"];
    }
    // Clean markers reconstruct to well under a millimetre.
    if (k != spike && k != a && k != b) { EXPECT_LT(m["residual_m"]["median"].get<double>(), 1e-4) << m["name"]; }
  }
  EXPECT_EQ(r["summary"]["filled_samples"], 20);
  EXPECT_EQ(r["summary"]["unfilled_samples"], 1);
  // Rigid motion: every bone keeps its rest length.
  for (const auto& bone : r["bones"]) {
    const int j = x.skeleton.index_of(bone["joint"].get<std::string>());
    EXPECT_LT(bone["std_m"].get<double>(), 1e-6) << bone.dump();
    EXPECT_NEAR(bone["mean_m"].get<double>(), x.skeleton.offset(j).norm(), 1e-5) << bone.dump();
  }
  if (reconstruction == "skeleton" && layout == "cmu41") {
    const MarkerLayout L = MarkerLayout::builtin("cmu41");
    for (int k = 0; k < K; ++k)
      EXPECT_EQ(r["markers"][k]["attached_to"], L.marker(*L.find(c.marker_names[k])).landmark.at) << c.marker_names[k];
  }
    // The page is self-contained and shows the findings.
  const std::string html = qa_html(r);
  EXPECT_EQ(html.find("http"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_NE(html.find("LKNE &lt;-&gt; RKNE"), std::string::npos);
  EXPECT_NE(html.find("20-24"), std::string::npos);
  EXPECT_NE(html.find("60-79"), std::string::npos);
  const std::string sum = qa_summary(r);
  EXPECT_NE(sum.find("LKNE<->RKNE frames 40-44"), std::string::npos) << sum;
  EXPECT_NE(sum.find("LFIN (5)"), std::string::npos) << sum;
}

TEST(TakeQa, FindsExactlyTheInjectedSpikeSwapAndGapSkeleton) { check_qa("skeleton", ""); }
TEST(TakeQa, FindsExactlyTheInjectedSpikeSwapAndGapSkeletonLayoutSegments) { check_qa("skeleton", "cmu41"); }
TEST(TakeQa, FindsExactlyTheInjectedSpikeSwapAndGapSolver) { check_qa("solver", ""); }

TEST(TakeQa, CleanTakeHasNoFindings) {
  Synthetic x = synthetic(40);
  const auto& c = model().config();
  const Json r = qa_report(x.take, x.solution, c.marker_names, c.joint_names, c.parents);
  EXPECT_EQ(r["summary"]["spike_ranges"], 0);
  EXPECT_EQ(r["summary"]["swap_ranges"], 0);
  EXPECT_EQ(r["summary"]["filled_samples"], 0);
  EXPECT_LT(r["summary"]["residual_max_m"].get<double>(), 1e-4);
  QaOptions o;
  o.reconstruction = "nonsense";
  EXPECT_THROW(qa_report(x.take, x.solution, c.marker_names, c.joint_names, c.parents, o), Error);
}

TEST(TakeExport, BvhRoundTripEveryUpAndUnit) {
  const Synthetic x = synthetic(30);
  const fs::path dir = test::temp_dir("take_bvh");
  for (const char* up : {"y", "z"})
    for (const char* units : {"cm", "m", "mm", "in"}) {
      BvhExportOptions o;
      o.up = up;
      o.units = units;
      const fs::path p = dir / (std::string(up) + units + ".bvh");
      export_bvh(p, x.skeleton, x.motion, o);
      const MotionFile back = read_bvh(p, bvh_read_options(o));
      ASSERT_EQ(back.skeleton.size(), x.skeleton.size());
      for (int j = 0; j < x.skeleton.size(); ++j) EXPECT_EQ(back.skeleton.name(j), x.skeleton.name(j));
      ASSERT_EQ(back.motion.frames, 30);
      double worst = 0;
      for (int f = 0; f < 30; ++f) {
        const Pose a = forward_kinematics(x.skeleton, x.motion, f), b = forward_kinematics(back.skeleton, back.motion, f);
        for (int j = 0; j < x.skeleton.size(); ++j) worst = std::max(worst, (a.positions[j] - b.positions[j]).norm());
      }
      EXPECT_LT(worst, 1e-3) << up << " " << units;
      if (std::string(units) == "cm" && std::string(up) == "y") {
        // Y up on disk: the Hips offset line of frame 0 has the root height in Y.
        const std::string text = read_file(p);
        EXPECT_NE(text.find("ROOT Hips"), std::string::npos);
      }
    }
  BvhExportOptions bad;
  bad.units = "ft";
  try {
    bvh_write_options(bad);
    ADD_FAILURE() << "ft accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("BVH units must be cm, m, mm, dm or in (got 'ft')"), std::string::npos)
        << e.what();
  }
  bad.units = "Millimetres";  // the spellings parse_length_unit knows
  EXPECT_DOUBLE_EQ(bvh_write_options(bad).units_per_metre, 1000.0);
  bad.units = "cm";
  bad.up = "x";
  EXPECT_THROW(bvh_write_options(bad), Error);
}

TEST(TakeExport, GltfLoadsBackWithTinygltf) {
  const Synthetic x = synthetic(25);
  const fs::path dir = test::temp_dir("take_gltf");
  const int J = x.skeleton.size();
  Mat3 C;
  C << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const Quat c(C);
  for (bool binary : {false, true}) {
    const fs::path p = dir / (binary ? "t.glb" : "t.gltf");
    GltfExportOptions o;
    o.binary = binary;
    export_gltf(p, x.skeleton, x.motion, o);
    tinygltf::TinyGLTF loader;
    tinygltf::Model m;
    std::string err, warn;
    const bool ok = binary ? loader.LoadBinaryFromFile(&m, &err, &warn, p.string())
                           : loader.LoadASCIIFromFile(&m, &err, &warn, p.string());
    ASSERT_TRUE(ok) << err;
    if (!binary) { EXPECT_NE(read_file(p).find("data:application/octet-stream;base64,"), std::string::npos); }
    ASSERT_EQ(static_cast<int>(m.nodes.size()), J);
    for (int j = 0; j < J; ++j) EXPECT_EQ(m.nodes[j].name, x.skeleton.name(j));
    EXPECT_EQ(m.nodes[0].children.size(), x.skeleton.children(0).size());
    ASSERT_EQ(m.animations.size(), 1u);
    const auto& an = m.animations[0];
    ASSERT_EQ(static_cast<int>(an.channels.size()), J + 1);
    EXPECT_EQ(an.channels[0].target_path, "translation");
    // Frame 7 of joint 5: the channel's sampler output, (x, y, z, w) in Y up.
    const int j = 5, f = 7;
    const tinygltf::AnimationChannel* ch = nullptr;
    for (const auto& cc : an.channels)
      if (cc.target_node == j && cc.target_path == "rotation") ch = &cc;
    ASSERT_NE(ch, nullptr);
    const auto& sam = an.samplers[ch->sampler];
    const auto& acc = m.accessors[sam.output];
    ASSERT_EQ(acc.count, 25u);
    const auto& bv = m.bufferViews[acc.bufferView];
    const unsigned char* d = m.buffers[bv.buffer].data.data() + bv.byteOffset + acc.byteOffset + static_cast<size_t>(f) * 16;
    float q[4];
    std::memcpy(q, d, 16);
    const Quat got(q[3], q[0], q[1], q[2]);
    const Quat want = c * x.motion.rotation(f, j) * c.conjugate();
    EXPECT_LT(got.angularDistance(want), 1e-5);
    // Times = frame / fps.
    const auto& tacc = m.accessors[sam.input];
    const auto& tbv = m.bufferViews[tacc.bufferView];
    float t7;
    std::memcpy(&t7, m.buffers[tbv.buffer].data.data() + tbv.byteOffset + 7 * 4, 4);
    EXPECT_NEAR(t7, 7.0 / 120.0, 1e-6);
    EXPECT_NEAR(tacc.maxValues.at(0), 24.0 / 120.0, 1e-6);
  }
}

TEST(TakeExport, FilledC3dWithoutOriginal) {
  Synthetic x = synthetic(20);
  Take& t = x.take;
  const int K = t.markers, g = marker("RTOE");
  for (int f = 5; f < 10; ++f) t.visible[static_cast<size_t>(f) * K + g] = 0;
  x.solution.valid[9] = 0;  // frame 9 not solved: RTOE stays missing there
  const auto& c = model().config();
  const C3dFile file = filled_c3d(nullptr, 0, t, t.input_labels, c.marker_names, x.solution);
  const fs::path p = test::temp_dir("take_c3d") / "f.c3d";
  write_c3d(p, file);
  const C3dFile back = read_c3d(p);
  EXPECT_EQ(back.point_labels, c.marker_names);
  EXPECT_EQ(back.frames, 20);
  EXPECT_DOUBLE_EQ(back.point_rate, 120.0);
  for (int f = 0; f < 20; ++f) {
    const float r = back.residual(f, g);
    if (f >= 5 && f < 9) EXPECT_EQ(r, 0.0f) << f;          // filled
    else if (f == 9) EXPECT_EQ(r, -1.0f) << f;             // missing
    else EXPECT_GT(r, 0.0f) << f;                          // observed
    if (r >= 0) {
      const Vec3 want = f >= 5 && f < 9 ? x.solution.marker_positions[static_cast<size_t>(f) * K + g]
                                        : Vec3(t.positions[static_cast<size_t>(f) * K + g].cast<double>());
      EXPECT_LT((back.point(f, g).cast<double>() * 0.001 - want).norm(), 1e-4) << f;
    }
  }
}

TEST(TakeRun, RealTakesSolveAndExport) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("take_run");
  TakeRunOptions o;
  o.input = test::data_path("markers/real/hdm05/HDM_dg_06-03_03_120.c3d");
  o.out_dir = dir;
  o.first = 20;
  o.frames = 40;
  o.bvh.up = "z";
  o.bvh.units = "mm";
  const TakeRunResult r = run_take(model(), o);
  EXPECT_EQ(r.take.frames, 40);
  EXPECT_EQ(r.take.labels.matched(), 41);
  EXPECT_EQ(r.take.labels.unlabelled, (std::vector<std::string>{"*0", "*1", "*2"}));
  EXPECT_EQ(r.frame.up, "z");
  EXPECT_EQ(r.written.size(), 6u);
  for (const auto& p : r.written) EXPECT_TRUE(fs::exists(p)) << p;
  // BVH: FK of the file read back = FK of the solved skeleton and motion;
  // its root follows the solved root joint.
  const Skeleton sk = solved_skeleton(model(), r.solution);
  const Motion mo = solved_motion(sk, r.solution);
  const MotionFile back = read_bvh(dir / "HDM_dg_06-03_03_120.bvh", bvh_read_options(o.bvh));
  ASSERT_EQ(back.motion.frames, 40);
  double worst = 0, root = 0;
  for (int f = 0; f < 40; ++f) {
    const Pose a = forward_kinematics(sk, mo, f), b = forward_kinematics(back.skeleton, back.motion, f);
    for (int j = 0; j < sk.size(); ++j) worst = std::max(worst, (a.positions[j] - b.positions[j]).norm());
    root = std::max(root, (b.positions[0] - r.solution.joint_positions[static_cast<size_t>(f) * sk.size()]).norm());
  }
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(root, 1e-3);
  // Filled C3D: the original's labels, rate and the slice's frames.
  const C3dFile orig = read_c3d(o.input), filled = read_c3d(dir / "HDM_dg_06-03_03_120_filled.c3d");
  EXPECT_EQ(filled.point_labels, orig.point_labels);
  EXPECT_EQ(filled.frames, 40);
  EXPECT_DOUBLE_EQ(filled.point_rate, orig.point_rate);
  EXPECT_EQ(filled.first_frame, orig.first_frame + 20);
  const int p = static_cast<int>(std::find(orig.point_labels.begin(), orig.point_labels.end(), "Daniel:LFHD") -
                                 orig.point_labels.begin());
  EXPECT_LT((filled.point(3, p) - orig.point(23, p)).norm(), 0.01f);  // mm, observed sample kept
  // QA report of the slice.
  const Json qa = load_json(dir / "HDM_dg_06-03_03_120_qa.json");
  EXPECT_EQ(qa["take"]["frames"], 40);
  EXPECT_EQ(qa["markers"].size(), 41u);
  EXPECT_EQ(qa["bones"].size(), 30u);
  EXPECT_LT(qa["summary"]["residual_median_m"].get<double>(), 0.03);
}

TEST(TakeRun, Cmu0101FilledC3dMarksTheFilledSamples) {
  OMC_REQUIRE_DATA();
  // RBAC is missing in the last 30 frames of 01_01 (2721-2750).
  const fs::path dir = test::temp_dir("take_0101_c3d");
  TakeRunOptions o;
  o.input = test::data_path("markers/real/cmu/01_01.c3d");
  o.out_dir = dir;
  o.first = 2700;
  o.formats = {"c3d", "qa"};
  const TakeRunResult r = run_take(model(), o);
  ASSERT_EQ(r.take.frames, 51);
  const C3dFile orig = read_c3d(o.input), f = read_c3d(dir / "01_01_filled.c3d");
  ASSERT_EQ(f.point_labels, orig.point_labels);
  ASSERT_EQ(f.frames, 51);
  const auto at = [&](const char* n) {
    return static_cast<int>(std::find(orig.point_labels.begin(), orig.point_labels.end(), n) - orig.point_labels.begin());
  };
  const int rbac = at("RBAC"), rbac1 = at("RBAC-1"), lfhd = at("LFHD");
  for (int i = 0; i < 51; ++i) {
    const int g = 2700 + i;
    ASSERT_EQ(orig.residual(g, rbac) < 0, i >= 21) << i;
    if (i >= 21) {
      EXPECT_EQ(f.residual(i, rbac), 0.0f) << i;  // filled by us
      EXPECT_GT(f.point(i, rbac).norm(), 100.0f) << i;
    } else {
      EXPECT_EQ(f.residual(i, rbac), orig.residual(g, rbac)) << i;
      EXPECT_LT((f.point(i, rbac) - orig.point(g, rbac)).norm(), 0.01f) << i;
    }
    // An unknown label's point keeps its own samples; observed ones stay.
    EXPECT_EQ(f.residual(i, rbac1), orig.residual(g, rbac1)) << i;
    EXPECT_EQ(f.residual(i, lfhd), orig.residual(g, lfhd)) << i;
    EXPECT_LT((f.point(i, lfhd) - orig.point(g, lfhd)).norm(), 0.01f) << i;
  }
  const Json& m = r.qa["markers"][marker("RBAC")];
  EXPECT_EQ(m["filled"], 30);
  EXPECT_EQ(m["filled_ranges"][0]["first"], 21);
  EXPECT_EQ(m["longest_gap_frames"], 30);
}

TEST(TakeRun, TrcYUpInputIsDetectedAndSolved) {
  // A TRC written Y up in mm (OpenSim's convention) from the synthetic take.
  const Synthetic x = synthetic(40);
  MarkerSequence seq;
  seq.labels = x.take.input_labels;
  for (auto& l : seq.labels) l = "Sub:" + l;
  seq.fps = 120;
  seq.frames = 40;
  seq.positions = x.take.positions;
  seq.visible = x.take.visible;
  const int K = x.take.markers;
  seq.visible[5 * K + 3] = 0;
  const fs::path dir = test::temp_dir("take_trc");
  TrcWriteOptions w;
  w.units = "mm";
  w.y_up = true;
  write_trc(dir / "walk.trc", seq, w);
  TakeRunOptions o;
  o.input = dir / "walk.trc";
  o.out_dir = dir / "out";
  o.formats = {"json", "c3d"};
  const TakeRunResult r = run_take(model(), o);
  EXPECT_EQ(r.take.format, "trc");
  EXPECT_EQ(r.frame.file_units, "mm");
  EXPECT_EQ(r.frame.up, "y") << r.frame.up_reason;
  EXPECT_EQ(r.take.labels.matched(), K);
  EXPECT_EQ(r.take.visible[5 * K + 3], 0);
  for (size_t i = 0; i < seq.positions.size(); ++i)
    if (seq.visible[i]) { ASSERT_LT((r.take.positions[i] - seq.positions[i]).norm(), 1e-4f) << i; }
  // Not a C3D input: the filled C3D is built from the markers (layout names, mm, Z up).
  const C3dFile f = read_c3d(dir / "out" / "walk_filled.c3d");
  EXPECT_EQ(f.point_labels, model().config().marker_names);
  EXPECT_EQ(f.residual(5, 3), 0.0f);
}

TEST(TakeRun, SfuNeedsAnSfu53Model) {
  OMC_REQUIRE_DATA();
  TakeRunOptions o;
  o.input = test::data_path("markers/real/sfu/0005_JumpRope001.txt");
  o.out_dir = test::temp_dir("take_sfu");
  try {
    run_take(model(), o);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no model for layout sfu53"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0005_JumpRope001.txt"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_empty(o.out_dir));
}

TEST(TakeRun, SfuReadsWithAnSfu53Layout) {
  OMC_REQUIRE_DATA();
  // With a model of layout sfu53 the take is accepted: every label maps, the
  // reader's Z-up metres need no conversion.
  SolverConfig c;
  c.layout = "sfu53";
  c.marker_names = MarkerLayout::builtin("sfu53").names();
  Take t = read_take(test::data_path("markers/real/sfu/0005_JumpRope001.txt"), c);
  EXPECT_EQ(t.format, "sfu");
  EXPECT_EQ(t.units, "mm");
  EXPECT_EQ(t.frames, 953);
  EXPECT_EQ(t.labels.matched(), 53);
  EXPECT_TRUE(t.labels.extra.empty());
  const TakeFrameReport r = normalise_take_frame(t, c.marker_names, c.layout);
  EXPECT_EQ(r.up, "z") << r.up_reason;
  EXPECT_EQ(r.scale, 1.0) << r.units_reason;
}

TEST(TakeRun, LabelMapFileAppliesAndChecksLayout) {
  OMC_REQUIRE_DATA();
  const fs::path dir = test::temp_dir("take_map");
  // Ignore the head markers of 01_01: they become missing (occluded throughout).
  write_file_atomic(dir / "map.json", R"({"layout": "cmu41", "map": {}, "ignore": ["LFHD", "RBAC-1"]})");
  TakeRunOptions o;
  o.input = test::data_path("markers/real/cmu/01_01.c3d");
  o.out_dir = dir / "out";
  o.label_map = dir / "map.json";
  o.frames = 30;
  o.formats = {"json"};
  const TakeRunResult r = run_take(model(), o);
  EXPECT_EQ(r.take.labels.missing, (std::vector<std::string>{"LFHD"}));
  EXPECT_EQ(r.take.labels.ignored, (std::vector<std::string>{"LFHD", "RBAC-1"}));
  EXPECT_TRUE(r.take.labels.unknown.empty());
  EXPECT_EQ(r.written.size(), 1u);
  write_file_atomic(dir / "sfu.json", R"({"layout": "sfu53", "map": {}})");
  o.label_map = dir / "sfu.json";
  EXPECT_THROW(run_take(model(), o), Error);
  EXPECT_THROW(parse_take_formats("bvh,obj"), Error);
  EXPECT_EQ(parse_take_formats("bvh, qa"), (std::set<std::string>{"bvh", "qa"}));
}

}  // namespace
}  // namespace omc
