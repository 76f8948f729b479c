// compare/real_take.hpp: the world alignment and the offset-free scores on
// synthetic data with a known answer (a known turn + shift between the
// worlds, known per-joint position and rotation offsets), and `openmocap
// compare --real-take` end to end on CMU 01_01 (shared data) plus bad input.
#include "openmocap/compare/real_take.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "markdown_rows.hpp"
#include "nfill_fixture.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/skeleton/kinematics.hpp"
#include "openmocap/solver/model_config.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

double angle_between(const Mat3& a, const Mat3& b) {
  return std::acos(std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
}

Quat random_turn(std::mt19937& rng, double max_rad) {
  std::uniform_real_distribution<double> u(-1, 1);
  Vec3 axis(u(rng), u(rng), u(rng));
  return Quat(Eigen::AngleAxisd(max_rad * u(rng), axis.normalized()));
}

/// The turn between the worlds: -90 deg about Z (as CMU 01_01) and a tilt.
RigidTransform known_transform() {
  RigidTransform T;
  T.R = (Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitZ()) * Eigen::AngleAxisd(0.05, Vec3::UnitX())).toRotationMatrix();
  T.t = Vec3(0.3, -1.2, 0.05);
  return T;
}

TEST(RealTakeAlign, RecoversTurnShiftAndCentroidOffset) {
  std::mt19937 rng(3);
  const RigidTransform T = known_transform();
  const Vec3 o(0.02, -0.03, 0.10);
  std::vector<Vec3> hips, cen;
  std::vector<Quat> rot;
  std::vector<std::uint8_t> ok;
  for (int f = 0; f < 200; ++f) {
    const double a = f * 0.03;
    hips.push_back(Vec3(2 * std::cos(a), 1.5 * std::sin(a), 0.9 + 0.05 * std::sin(5 * a)));
    rot.push_back(Quat(Eigen::AngleAxisd(a, Vec3::UnitZ())) * random_turn(rng, 0.3));
    cen.push_back(T * (hips.back() + rot.back() * o));
    ok.push_back(f % 7 != 0);  // some frames without every root marker
  }
  cen[7] = Vec3(100, 100, 100);  // not ok: must not be used
  double rms = 1;
  Vec3 off;
  const RigidTransform got = align_reference_world(hips, rot, cen, ok, &rms, &off);
  EXPECT_LT(angle_between(got.R, T.R), 1e-6);
  EXPECT_LT((got.t - T.t).norm(), 1e-6);
  EXPECT_LT((off - o).norm(), 1e-6);
  EXPECT_LT(rms, 1e-6);
}

TEST(RealTakeAlign, RefusesTooFewFramesAndALineTrack) {
  std::vector<Vec3> h = {Vec3(0, 0, 1), Vec3(1, 0, 1)}, c = h;
  std::vector<Quat> q(2, Quat::Identity());
  std::vector<std::uint8_t> ok(2, 1);
  EXPECT_THROW(align_reference_world(h, q, c, ok), Error);
  h.clear();
  for (int f = 0; f < 50; ++f) h.push_back(Vec3(0.1 * f, 0, 1));
  c = h;
  q.assign(50, Quat::Identity());
  ok.assign(50, 1);
  try {
    align_reference_world(h, q, c, ok);
    FAIL() << "a straight track leaves the turn open";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("plane"), std::string::npos) << e.what();
  }
}

/// The shipped model's card (layout, names, parents): in the repository.
SolverConfig shipped_config() {
  const fs::path dir = test::source_dir() / "models" / "default";
  return ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string()).config;
}

/// A reference motion on the model's joints, its take in another world, and
/// known per-joint offsets of a fake "method".
struct Synthetic {
  SolverConfig config = shipped_config();
  MotionFile ref;
  Take take;
  RigidTransform T = known_transform();
};

Synthetic make_synthetic(int frames) {
  Synthetic s;
  const SolverConfig& c = s.config;
  const int J = c.num_joints(), K = c.num_markers();
  std::mt19937 rng(5);
  for (int j = 0; j < J; ++j)
    s.ref.skeleton.add_joint(c.joint_names[j], c.parents[j], c.parents[j] < 0 ? Vec3::Zero() : Vec3(0.02, 0.01, 0.1));
  s.ref.motion = Motion::identity(frames, J, 120);
  for (int f = 0; f < frames; ++f) {
    const double a = f * 0.02;
    s.ref.motion.root_positions[f] = Vec3(1.5 * std::cos(a), std::sin(a), 0.95);
    for (int j = 0; j < J; ++j)
      s.ref.motion.rotation(f, j) =
          (j == 0 ? Quat(Eigen::AngleAxisd(a, Vec3::UnitZ())) : Quat::Identity()) * random_turn(rng, 0.4);
  }
  // Markers: every one rides on the root, spread around the centroid offset.
  Take& t = s.take;
  t.source = "synthetic.c3d";
  t.frames = frames;
  t.markers = K;
  t.positions.resize(static_cast<size_t>(frames) * K);
  t.visible.assign(t.positions.size(), 1);
  Pose p;
  for (int f = 0; f < frames; ++f) {
    forward_kinematics(s.ref.skeleton, s.ref.motion, f, p);
    for (int k = 0; k < K; ++k) {
      const Vec3 local(0.01 + 0.1 * std::cos(k * 1.3), 0.1 * std::sin(k * 1.3), 0.05 * (k % 3));
      t.positions[static_cast<size_t>(f) * K + k] = (s.T * (p.positions[0] + p.rotations[0] * local)).cast<float>();
    }
  }
  t.visible[5] = 0;  // a hidden sample
  t.positions[5] = Vec3f(NAN, NAN, NAN);
  return s;
}

TEST(RealTakeScore, OffsetFreeScoresRemoveConstantOffsets) {
  const Synthetic s = make_synthetic(150);
  const RealTake rt = make_real_take(s.take, s.ref, s.config, "synthetic.asf:synthetic.amc");
  ASSERT_EQ(rt.model_joints.size(), static_cast<size_t>(s.config.num_joints()));
  EXPECT_LT(angle_between(rt.reference_to_take.R, s.T.R), 1e-4);
  EXPECT_LT((rt.reference_to_take.t - s.T.t).norm(), 1e-5);
  // The reference joints are in the take's world.
  Pose p;
  forward_kinematics(s.ref.skeleton, s.ref.motion, 42, p);
  const int M = static_cast<int>(rt.model_joints.size());
  EXPECT_LT((rt.ref_positions[42 * M + 3] - s.T * p.positions[rt.reference_joints[3]]).norm(), 1e-3);

  // A method off by a constant vector per joint (in the root frame) and a
  // constant rotation per joint: raw JPE = mean |offset|, offset-free ~ 0.
  const int J = s.config.num_joints();
  std::vector<Vec3> off(J);
  std::vector<Quat> rot_off(J);
  std::mt19937 rng(9);
  double mean_off = 0;
  for (int j = 0; j < J; ++j) {
    off[j] = Vec3(0.01 * (j % 5), -0.02, 0.005 * j / 3.0);
    rot_off[j] = random_turn(rng, 0.5);
    mean_off += off[j].norm() / J;
  }
  RealTakeScore score(rt), exact(rt);
  std::vector<Vec3> joints(J), ref_joints(J);
  std::vector<Quat> rots(J), ref_rots(J);
  for (int f = 0; f < rt.frames; ++f) {
    for (int m = 0; m < M; ++m) {
      const int j = rt.model_joints[m];
      const size_t q = static_cast<size_t>(f) * M + m;
      joints[j] = rt.ref_positions[q] + rt.ref_root[f] * off[j];
      rots[j] = rt.ref_rotations[q] * rot_off[j];
      ref_joints[j] = rt.ref_positions[q];
      ref_rots[j] = rt.ref_rotations[q];
    }
    score.add_frame(f, joints, rots);
    exact.add_frame(f, ref_joints, ref_rots);
  }
  const auto r = score.result();
  EXPECT_EQ(r.frames, 150);
  EXPECT_NEAR(r.jpe_cm, 100 * mean_off, 1e-6);
  EXPECT_LT(r.jpe_offset_free_cm, 1e-6);
  EXPECT_LT(r.joe_offset_free_deg, 1e-3);
  EXPECT_NEAR(r.offset_cm[4], 100 * off[rt.model_joints[4]].norm(), 1e-6);
  const auto e = exact.result();
  EXPECT_LT(e.jpe_cm, 1e-9);
  // Motion that is not a constant offset stays in the offset-free JPE.
  RealTakeScore jitter(rt);
  for (int f = 0; f < rt.frames; ++f) {
    for (int m = 0; m < M; ++m) {
      const size_t q = static_cast<size_t>(f) * M + m;
      joints[rt.model_joints[m]] = rt.ref_positions[q] + Vec3(f % 2 ? 0.01 : -0.01, 0, 0);
      rots[rt.model_joints[m]] = rt.ref_rotations[q];
    }
    jitter.add_frame(f, joints, rots);
  }
  EXPECT_NEAR(jitter.result().jpe_offset_free_cm, 1.0, 0.01);
}

TEST(RealTakeScore, BadInputNamesTheFiles) {
  Synthetic s = make_synthetic(20);
  Take shorter = s.take;
  shorter.frames = 19;
  shorter.positions.resize(19u * shorter.markers);
  shorter.visible.resize(shorter.positions.size());
  try {
    make_real_take(shorter, s.ref, s.config, "x.asf:x.amc");
    FAIL() << "frame counts differ";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("synthetic.c3d"), std::string::npos) << w;
    EXPECT_NE(w.find("x.amc"), std::string::npos) << w;
    EXPECT_NE(w.find("19 frames"), std::string::npos) << w;
  }
  MotionFile other = s.ref;
  for (int j = 0; j < other.skeleton.size(); ++j) other.skeleton.set_name(j, "bone" + std::to_string(j));
  try {
    make_real_take(s.take, other, s.config, "y.asf:y.amc");
    FAIL() << "no joint maps";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no model joint"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_reference_spec("01.asf"), Error);
  EXPECT_THROW(parse_reference_spec("01.amc:01.asf"), Error);
  EXPECT_EQ(parse_reference_spec("a/01.asf:b/01_01.amc").second, fs::path("b/01_01.amc"));
}

TEST(RealTakeSplice, ReplacesItsOwnSectionOnly) {
  const std::string doc = "# R\n\n<!-- begin openmocap compare -->\nX\n<!-- end openmocap compare -->\n";
  const std::string one = splice_marked(doc, "A\n", kRealTakeBegin, kRealTakeEnd);
  EXPECT_NE(one.find("X\n"), std::string::npos);
  const std::string two = splice_marked(one, "B\n", kRealTakeBegin, kRealTakeEnd);
  EXPECT_EQ(two.find("A\n"), std::string::npos);
  EXPECT_NE(two.find("B\n"), std::string::npos);
  EXPECT_EQ(two.find(kRealTakeBegin), two.rfind(kRealTakeBegin));
  EXPECT_THROW(splice_marked(std::string(kRealTakeBegin) + "\nno end\n", "C", kRealTakeBegin, kRealTakeEnd), Error);
}

// --- the CLI ------------------------------------------------------------------

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }
test::CommandResult cli(const std::string& args) { return test::run_command(q(test::cli_path()) + " " + args); }

int lines(const std::string& s) {
  int n = 0;
  for (const auto l : split_lines(s)) n += l.empty() ? 0 : 1;
  return n;
}

std::string reference_arg() {
  return q(test::data_path("motions/cmu-asfamc/01.asf").string() + ":" +
           test::data_path("motions/cmu-asfamc/01_01.amc").string());
}

TEST(RealTakeCli, Cmu01_01AgainstItsAmcSolve) {
  OMC_REQUIRE_DATA();
  const fs::path c3d = test::data_path("markers/real/cmu/01_01.c3d");
  if (!fs::exists(c3d) || !fs::exists(test::data_path("motions/cmu-asfamc/01_01.amc")))
    GTEST_SKIP() << "CMU 01_01 not found";
  const fs::path dir = test::temp_dir("real_take_cli");
  const fs::path md = dir / "out.md";
  write_file_atomic(md, "# doc\n\nkept\n");
  const std::string args = "compare --real-take " + q(c3d) + " --reference " + reference_arg() +
                           " --solvers openmocap=" + q(test::source_dir() / "models/default") +
                           " ik-gt --max-frames 120 --quiet --out " + q(md);
  const auto r = cli(args);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ik-gt"), std::string::npos) << "the skipped method is reported: " << r.output;
  const std::string doc = read_file(md);
  EXPECT_NE(doc.find("kept"), std::string::npos);
  EXPECT_EQ(test::table_rows_after(doc, "Real take against its reference solve"), std::vector<std::string>{"openmocap"});
  const Json j = load_json(dir / "out.real-take.json");
  const Json& m = j["methods"][0];
  EXPECT_EQ(m["frames"].get<int>(), 120);
  EXPECT_GT(m["jpe_cm"].get<double>(), 0.5);
  EXPECT_LT(m["jpe_cm"].get<double>(), 15.0);
  EXPECT_LT(m["jpe_offset_free_cm"].get<double>(), m["jpe_cm"].get<double>());
  EXPECT_LT(m["joe_offset_free_deg"].get<double>(), 30.0);
  EXPECT_EQ(j["take"]["joints"].size(), 31u);
  // AMC -> C3D world: +90 deg about Z (the inverse of RESULTS' C3D -> AMC turn).
  EXPECT_NEAR(std::abs(j["take"]["alignment"]["yaw_deg"].get<double>()), 90.0, 1.0);
  EXPECT_LT(j["take"]["alignment"]["rms_m"].get<double>(), 0.03);
  EXPECT_EQ(j["skipped"][0]["label"], "ik-gt");
  // A rerun replaces its section.
  ASSERT_EQ(cli(args).exit_code, 0);
  const std::string again = read_file(md);
  EXPECT_EQ(again.find(kRealTakeBegin), again.rfind(kRealTakeBegin));
}

// The registry's needs_ground_truth methods are skipped before anything is
// loaded (the files here are empty); any other method is run.
TEST(RealTakeCompare, SkipsExactlyTheMethodsThatNeedGroundTruth) {
  const fs::path dir = test::temp_dir("real_take_skip");
  RealTakeCompareOptions o;
  o.take = dir / "t.c3d";
  o.asf = dir / "s.asf";
  o.amc = dir / "m.amc";
  for (const auto& p : {o.take, o.asf, o.amc}) write_file_atomic(p, "");
  o.methods.default_model = test::source_dir() / "models" / "default";
  for (const auto& k : method_kinds())
    if (k.needs_ground_truth) o.solvers.push_back(k.name);
  ASSERT_EQ(o.solvers.size(), 2u);
  const Json r = run_real_take_comparison(o);
  EXPECT_TRUE(r["methods"].empty());
  std::vector<std::string> skipped;
  for (const auto& x : r["skipped"]) {
    skipped.push_back(x["label"].get<std::string>());
    EXPECT_NE(x["reason"].get<std::string>().find("ground truth"), std::string::npos);
  }
  EXPECT_EQ(skipped, o.solvers);
  // ik-markers needs none: it is run, and the empty take is an error.
  o.solvers = {"ik-markers"};
  EXPECT_THROW(run_real_take_comparison(o), Error);
}

// neighbour-fill on a real take is the registry's method, its subject
// calibrated from the take's markers.
TEST(RealTakeCompare, NeighbourFillRunsOnCmu01_01) {
  OMC_REQUIRE_DATA();
  const fs::path c3d = test::data_path("markers/real/cmu/01_01.c3d");
  if (!fs::exists(c3d) || !fs::exists(test::data_path("motions/cmu-asfamc/01_01.amc")))
    GTEST_SKIP() << "CMU 01_01 not found";
  RealTakeCompareOptions o;
  o.take = c3d;
  o.asf = test::data_path("motions/cmu-asfamc/01.asf");
  o.amc = test::data_path("motions/cmu-asfamc/01_01.amc");
  o.solvers = {"neighbour-fill=" + test::tiny_neighbour_fill_model().string(), "hybrid"};
  o.methods.default_model = test::source_dir() / "models" / "default";
  o.methods.calib_frames = 60;
  o.methods.calib_solve_frames = 4;
  o.take_options.max_frames = 120;
  const Json r = run_real_take_comparison(o);
  ASSERT_EQ(r["methods"].size(), 1u);
  const Json& m = r["methods"][0];
  EXPECT_EQ(m["label"], "neighbour-fill");
  EXPECT_EQ(m["info"]["subject"], "markers (real take)");
  EXPECT_EQ(m["info"]["calibrations"], 1);
  EXPECT_EQ(m["frames"].get<int>() + m["invalid_frames"].get<int>() + m["excluded_frames"].get<int>(), 120);
  EXPECT_GT(m["frames"].get<int>(), 100);
  EXPECT_TRUE(m["jpe_cm"].is_number());
  ASSERT_EQ(r["skipped"].size(), 1u);
  EXPECT_EQ(r["skipped"][0]["label"], "hybrid");
  EXPECT_NE(real_take_markdown(r).find("neighbour-fill rows"), std::string::npos);
}

TEST(RealTakeCli, BadInputIsOneLineAndExitOne) {
  const fs::path dir = test::temp_dir("real_take_bad");
  auto r = cli("compare --real-take " + q(dir / "missing.c3d") + " --reference a.asf:b.amc --out " + q(dir / "o.md"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find("missing.c3d"), std::string::npos) << r.output;
  r = cli("compare --real-take " + q(dir / "missing.c3d") + " --reference 01.asf --out " + q(dir / "o.md"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(lines(r.output), 1) << r.output;
  EXPECT_NE(r.output.find("SKELETON.asf:MOTION.amc"), std::string::npos) << r.output;
  r = cli("compare --real-take " + q(dir / "missing.c3d") + " --out " + q(dir / "o.md"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--reference"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o.md"));
}

}  // namespace
}  // namespace omc
