#include "openmocap/take/viewer_page.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "../viewer/tiny_solution.hpp"
#include "openmocap/body/body.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/take/exports.hpp"

namespace omc {
namespace {

std::string b64_decode(const std::string& s) {
  const auto bytes = base64_decode(s);
  EXPECT_TRUE(bytes.has_value()) << s.substr(0, 40);
  return bytes.value_or("");
}

std::vector<float> floats(const std::string& b64) {
  const std::string bytes = b64_decode(b64);
  std::vector<float> v(bytes.size() / 4);
  std::memcpy(v.data(), bytes.data(), v.size() * 4);
  return v;
}

size_t count(const std::string& hay, const std::string& needle) {
  size_t n = 0;
  for (size_t p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
  return n;
}

/// The error message of f(), or "" when it does not throw omc::Error.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ViewerPage, Base64MatchesRfc4648Vectors) {
  EXPECT_EQ(base64_encode(""), "");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("foo"), "Zm9v");
  EXPECT_EQ(base64_encode("foob"), "Zm9vYg==");
  EXPECT_EQ(base64_encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64_encode(std::string("\xff\x00\x80", 3)), "/wCA");
}

TEST(ViewerPage, Base64DecodeInvertsEncodeAndRejectsJunk) {
  for (const std::string& t : std::vector<std::string>{"", "f", "fo", "foo", "foob", "fooba", "foobar",
                                                       std::string("\xff\x00\x80\x01", 4)})
    EXPECT_EQ(base64_decode(base64_encode(t)), t);
  EXPECT_FALSE(base64_decode("Zm9"));     // not a multiple of 4
  EXPECT_FALSE(base64_decode("Zm9v!A=="));  // not the alphabet
  EXPECT_FALSE(base64_decode("Z=9v"));    // padding inside
  EXPECT_FALSE(base64_decode("Zm9vYg=a"));
}

TEST(ViewerPage, JsonEscapingKeepsScriptBlockClosedAndRoundTrips) {
  const Json j = {{"label", "</script><script>alert(1)</script><!-- & >"}};
  const std::string esc = escape_json_for_script(j.dump());
  EXPECT_EQ(esc.find('<'), std::string::npos);
  EXPECT_EQ(esc.find('>'), std::string::npos);
  EXPECT_EQ(esc.find('&'), std::string::npos);
  EXPECT_EQ(Json::parse(esc), j);  // \u003c etc. decode to the same text
}

TEST(ViewerPage, ScriptEscapingBreaksOnlyClosingTags) {
  EXPECT_EQ(escape_script_text("var s='</script>';"), "var s='<\\/script>';");
  EXPECT_EQ(escape_script_text("a</SCRIPT b</sCrIpT"), "a<\\/SCRIPT b<\\/sCrIpT");
  EXPECT_EQ(escape_script_text("if(a</scrip)x</"), "if(a</scrip)x</");
}

TEST(ViewerPage, DataPacksFramesAsFloat32WithNaNForMissing) {
  Json s = test::tiny_solution(20, 30.0);
  s["valid"][3] = false;
  s["joints"][3][1] = nullptr;  // the solver writes null for a value it could not compute
  ViewerPageOptions o;
  o.shift_threshold = 0.05;
  const Json d = viewer_page_data(s, o);
  EXPECT_EQ(d["format"], "openmocap-viewer-data");
  EXPECT_EQ(d["frames"], 20);
  EXPECT_EQ(d["fps"], 30.0);
  EXPECT_EQ(d["title"], "tiny_take.c3d");
  EXPECT_EQ(d["shift_threshold"], 0.05);
  EXPECT_EQ(d["joint_names"], s["joint_names"]);
  EXPECT_EQ(d["marker_names"], s["marker_names"]);
  EXPECT_EQ(d["parents"], s["parents"]);
  const size_t J = s["joint_names"].size(), K = s["marker_names"].size();

  const auto joints = floats(d["joints"]);
  ASSERT_EQ(joints.size(), 20 * J * 3);
  for (size_t f = 0; f < 20; ++f)
    for (size_t j = 0; j < J; ++j)
      for (int c = 0; c < 3; ++c) {
        const float v = joints[(f * J + j) * 3 + c];
        if (f == 3 && j == 1)
          EXPECT_TRUE(std::isnan(v));
        else
          EXPECT_FLOAT_EQ(v, s["joints"][f][j][c].get<double>()) << f << " " << j << " " << c;
      }
  const auto input = floats(d["input_markers"]);
  const auto markers = floats(d["markers"]);
  ASSERT_EQ(input.size(), 20 * K * 3);
  ASSERT_EQ(markers.size(), 20 * K * 3);
  size_t missing = 0;
  for (size_t f = 0; f < 20; ++f)
    for (size_t k = 0; k < K; ++k) {
      const Json& p = s["input_markers"][f][k];
      const float x = input[(f * K + k) * 3];
      if (p.is_null()) {
        EXPECT_TRUE(std::isnan(x));
        ++missing;
      } else {
        EXPECT_FLOAT_EQ(x, p[0].get<double>());
      }
      EXPECT_FLOAT_EQ(markers[(f * K + k) * 3 + 2], s["markers"][f][k][2].get<double>());
    }
  EXPECT_GT(missing, 0u);
  const std::string valid = b64_decode(d["valid"]);
  ASSERT_EQ(valid.size(), 20u);
  for (size_t f = 0; f < 20; ++f) EXPECT_EQ(valid[f], f == 3 ? 0 : 1);
  ASSERT_EQ(d["cameras"].size(), 4u);
  EXPECT_EQ(d["cameras"][0]["name"], "cam1");
}

TEST(ViewerPage, InputMarkersAreOptional) {
  Json s = test::tiny_solution(5);
  s.erase("input_markers");
  s.erase("cameras");
  s.erase("valid");
  const Json d = viewer_page_data(s);
  EXPECT_FALSE(d.contains("input_markers"));
  EXPECT_EQ(d["cameras"], Json::array());
  EXPECT_EQ(b64_decode(d["valid"]), std::string(5, '\1'));
}

TEST(ViewerPage, CameraOrientationFormsGiveTheViewingDirection) {
  Json s = test::tiny_solution(3);
  s["cameras"] = Json::array({
      {{"position", {1, 2, 3}}, {"look_at", {1, 2, 0}}},
      // OpenCV camera-to-world: third column = viewing direction = +X.
      {{"position", {0, 0, 1}}, {"orientation", {{0, 0, 1}, {-1, 0, 0}, {0, -1, 0}}}},
      // Rotation of 90 deg about +Y: R * (0, 0, 1) = (1, 0, 0).
      {{"position", {0, 0, 1}}, {"quaternion", {std::sqrt(0.5), 0, std::sqrt(0.5), 0}}},
  });
  const Json d = viewer_page_data(s);
  ASSERT_EQ(d["cameras"].size(), 3u);
  const double expect[3][3] = {{1, 2, 2}, {1, 0, 1}, {1, 0, 1}};  // position + unit direction
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d["cameras"][c]["look_at"][k].get<double>(), expect[c][k], 1e-9) << c;
}

TEST(ViewerPage, BadSolutionsNameTheFileAndThePlace) {
  ViewerPageOptions o;
  o.source = "take.json";
  auto err = [&](const Json& s) { return error_of([&] { viewer_page_data(s, o); }); };
  const Json good = test::tiny_solution(4);

  EXPECT_NE(err(Json::array()).find("take.json"), std::string::npos);
  {
    Json s = good;
    s["format"] = "openmocap-rig";
    const auto e = err(s);
    EXPECT_NE(e.find("take.json"), std::string::npos);
    EXPECT_NE(e.find("not an openmocap solve result"), std::string::npos) << e;
  }
  {
    Json s = good;
    s.erase("joints");
    EXPECT_NE(err(s).find("missing key 'joints'"), std::string::npos);
  }
  {
    Json s = good;
    s["frames"] = 7;
    EXPECT_NE(err(s).find("'frames'"), std::string::npos);
  }
  {
    Json s = good;
    s["markers"][2][1] = {1.0, 2.0};
    const auto e = err(s);
    EXPECT_NE(e.find("frame 2, point 1"), std::string::npos) << e;
  }
  {
    Json s = good;
    s["input_markers"][1].erase(0);
    EXPECT_NE(err(s).find("'input_markers', frame 1"), std::string::npos);
  }
  {
    Json s = good;
    s["joints"][0][0][2] = "x";
    EXPECT_NE(err(s).find("not a number"), std::string::npos);
  }
  {
    Json s = good;
    s["parents"][3] = 99;
    EXPECT_NE(err(s).find("parent 99"), std::string::npos);
  }
  {
    Json s = good;
    s["fps"] = 0;
    EXPECT_NE(err(s).find("'fps'"), std::string::npos);
  }
  {
    Json s = good;
    s["cameras"][1] = {{"position", {0, 0, 1}}};
    EXPECT_NE(err(s).find("cameras[1]"), std::string::npos);
  }
  {
    Json s = good;
    s["cameras"][0]["look_at"] = s["cameras"][0]["position"];
    EXPECT_NE(err(s).find("zero"), std::string::npos);
  }
  o.shift_threshold = -1;
  EXPECT_NE(err(good).find("threshold"), std::string::npos);
  EXPECT_EQ(error_of([&] { viewer_page_data(good); }), "");
}

/// The tiny take with the procedural body bound to its 11 joints.
Json tiny_with_mesh(int frames) {
  Json s = test::tiny_solution(frames);
  static const auto body = make_body(BodyKind::Procedural)->build();
  s["mesh"] = body_mesh_json(*body, s["joint_names"].get<std::vector<std::string>>(), "procedural");
  return s;
}

TEST(ViewerPage, MeshIsPassedOnWithTheRotations) {
  const Json s = tiny_with_mesh(4);
  const Json d = viewer_page_data(s);
  ASSERT_TRUE(d.contains("mesh"));
  EXPECT_EQ(d["mesh"], s["mesh"]);
  const auto rot = floats(d["rotations"]);
  ASSERT_EQ(rot.size(), 4u * 11 * 4);
  EXPECT_EQ(rot[0], 1.f);  // (w, x, y, z) as in the result
  EXPECT_EQ(rot[1], 0.f);
  // A rig joint the tiny skeleton lacks (LeftForeArm) weighs on its ancestor (LeftArm).
  const BodyMeshData m = read_body_mesh_json(d["mesh"], "t");
  EXPECT_EQ(m.bind.size(), 11u);
  // Without a mesh: no rotations either.
  EXPECT_FALSE(viewer_page_data(test::tiny_solution(4)).contains("rotations"));
}

TEST(ViewerPage, MalformedMeshNamesTheFileAndTheKey) {
  ViewerPageOptions o;
  o.source = "take.json";
  const Json good = tiny_with_mesh(3);
  ASSERT_EQ(error_of([&] { viewer_page_data(good, o); }), "");
  auto expect_err = [&](const Json& s, const std::string& key) {
    const std::string e = error_of([&] { viewer_page_data(s, o); });
    EXPECT_NE(e.find("take.json"), std::string::npos) << e;
    EXPECT_NE(e.find(key), std::string::npos) << "expected '" << key << "' in: " << e;
  };
  // Rewrites the bytes of one base64 key.
  auto with_bytes = [&](const char* key, auto edit) {
    Json s = good;
    std::string b = b64_decode(s["mesh"][key].get<std::string>());
    edit(b);
    s["mesh"][key] = base64_encode(b);
    return s;
  };
  {
    Json s = good;
    s["mesh"] = "a body";
    expect_err(s, "'mesh'");
  }
  {
    Json s = good;
    s["mesh"]["format"] = "glTF";
    expect_err(s, "'mesh.format'");
  }
  {
    Json s = good;
    s["mesh"].erase("positions");
    expect_err(s, "'mesh.positions'");
  }
  {
    Json s = good;
    s["mesh"]["indices"] = "not base64!";
    expect_err(s, "'mesh.indices' is not valid base64");
  }
  expect_err(with_bytes("positions", [](std::string& b) { b.resize(b.size() - 12); }), "'mesh.positions' holds");
  {
    Json s = good;
    s["mesh"]["vertices"] = -3;
    expect_err(s, "'mesh.vertices'");
  }
  expect_err(with_bytes("indices",
                        [](std::string& b) {
                          const std::uint32_t big = 1u << 30;
                          std::memcpy(b.data() + 4, &big, 4);
                        }),
             "'mesh.indices': triangle 0");
  expect_err(with_bytes("positions",
                        [](std::string& b) {
                          const float nan = NAN;
                          std::memcpy(b.data(), &nan, 4);
                        }),
             "'mesh.positions': vertex 0");
  expect_err(with_bytes("skin_weights",
                        [](std::string& b) {
                          const float w = 0.5f;
                          std::memcpy(b.data(), &w, 4);
                          std::memcpy(b.data() + 4, &w, 4);
                          std::memcpy(b.data() + 8, &w, 4);
                        }),
             "'mesh.skin_weights': the weights of vertex 0");
  expect_err(with_bytes("skin_joints",
                        [](std::string& b) {
                          const std::uint16_t j = 11;
                          std::memcpy(b.data(), &j, 2);
                        }),
             "'mesh.skin_joints': vertex 0 has joint 11");
  {
    Json s = good;
    s["mesh"]["bind"].erase(0);
    expect_err(s, "'mesh.bind'");
  }
  {
    Json s = good;
    s["mesh"]["bind"][0] = "x";
    expect_err(s, "'mesh.bind', joint 0");
  }
  {
    Json s = good;
    s["mesh"]["joint_names"][1] = "Chest";
    expect_err(s, "'mesh.joint_names' differs");
  }
  {
    Json s = good;
    s.erase("rotations");
    expect_err(s, "missing key 'rotations'");
  }
  {
    Json s = good;
    s["rotations"][1][2] = {1.0, 0.0, 0.0};
    expect_err(s, "'rotations', frame 1, point 2");
  }
}

TEST(ViewerPage, PageInlinesBundleAndEscapedData) {
  Json s = test::tiny_solution(6);
  s["marker_names"][0] = "</script><script>window.pwned=1</script>";
  ViewerPageOptions o;
  o.title = "Take <1> & \"2\"";
  if (!viewer_bundle_available()) {
    const auto e = error_of([&] { viewer_page_html(s, o); });
    EXPECT_NE(e.find("without the viewer bundle"), std::string::npos) << e;
    GTEST_SKIP() << "built without the viewer bundle (node/npm missing at build time)";
  }
  const std::string html = viewer_page_html(s, o);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("<title>Take &lt;1&gt; &amp; &quot;2&quot;</title>"), std::string::npos);
  // Exactly the data block and the bundle: a label cannot open or close a script.
  EXPECT_EQ(count(html, "<script"), 2u);
  EXPECT_EQ(count(html, "</script>"), 2u);
  const std::string open = "<script id=\"omc-data\" type=\"application/json\">";
  const size_t a = html.find(open);
  ASSERT_NE(a, std::string::npos);
  const size_t b = html.find("</script>", a);
  const Json data = Json::parse(html.substr(a + open.size(), b - a - open.size()));
  EXPECT_EQ(data["marker_names"][0], "</script><script>window.pwned=1</script>");
  EXPECT_EQ(data["title"], o.title);
  // The bundle is three.js + our viewer, inlined: no external resource at view time.
  const std::string_view js = viewer_bundle_js();
  EXPECT_GT(js.size(), 100000u);
  EXPECT_NE(html.find("omcViewer"), std::string::npos);
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
}

TEST(ViewerPage, WritePageCreatesTheFile) {
  if (!viewer_bundle_available()) GTEST_SKIP() << "built without the viewer bundle";
  const auto dir = std::filesystem::temp_directory_path() / "omc_viewer_page_test";
  std::filesystem::create_directories(dir);
  const auto path = dir / "take.html";
  write_viewer_page(path, test::tiny_solution(4));
  EXPECT_GT(std::filesystem::file_size(path), viewer_bundle_js().size());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace omc
