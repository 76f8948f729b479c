// `openmocap view`: writes the page, and bad input gives one clear error line
// and exit 1.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

#include "openmocap/core/file.hpp"
#include "openmocap/body/body.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/take/exports.hpp"
#include "openmocap/take/viewer_page.hpp"
#include "test_data.hpp"
#include "tiny_solution.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

test::CommandResult view(const std::string& args) {
  return test::run_command("'" + test::cli_path().string() + "' view " + args);
}

/// The data block of a written page.
Json page_data(const fs::path& page) {
  const std::string html = read_file(page);
  std::smatch m;
  EXPECT_TRUE(std::regex_search(html, m, std::regex(R"(<script id="omc-data" type="application/json">([^<]*)</script>)")));
  return Json::parse(m[1].str());
}

void expect_one_error_line(const test::CommandResult& r, const std::string& what) {
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_EQ(r.output.rfind("openmocap: error: ", 0), 0u) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_NE(r.output.find(what), std::string::npos) << r.output;
}

TEST(ViewCli, WritesThePageWithTitleThresholdAndRig) {
  const fs::path dir = test::temp_dir("view_cli");
  save_json(dir / "take.json", test::tiny_solution(12));
  if (!viewer_bundle_available()) {
    expect_one_error_line(view("'" + (dir / "take.json").string() + "' --out '" + (dir / "x.html").string() + "'"),
                          "without the viewer bundle");
    GTEST_SKIP() << "built without the viewer bundle";
  }
  // Default output: RESULT with extension .html.
  auto r = view("'" + (dir / "take.json").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(dir / "take.html"));
  EXPECT_EQ(page_data(dir / "take.html")["shift_threshold"], 0.03);

  r = view("'" + (dir / "take.json").string() + "' --out '" + (dir / "sub" / "p.html").string() +
           "' --title 'My take' --shift-threshold 0.05 --rig sparse6");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json d = page_data(dir / "sub" / "p.html");
  EXPECT_EQ(d["title"], "My take");
  EXPECT_EQ(d["shift_threshold"], 0.05);
  EXPECT_EQ(d["frames"], 12);
  EXPECT_EQ(d["cameras"].size(), 6u);  // the rig replaces the take's own 4 cameras
  fs::remove_all(dir);
}

TEST(ViewCli, BadInputIsOneClearError) {
  const fs::path dir = test::temp_dir("view_cli_bad");
  const std::string out = " --out '" + (dir / "x.html").string() + "'";
  if (!viewer_bundle_available()) GTEST_SKIP() << "built without the viewer bundle (checked in the test above)";
  expect_one_error_line(view("'" + (dir / "missing.json").string() + "'" + out), "missing.json");

  write_file_atomic(dir / "broken.json", "{\"format\": \"openmocap-solve\", \"joints\": [");
  expect_one_error_line(view("'" + (dir / "broken.json").string() + "'" + out), "broken.json");

  save_json(dir / "rig.json", Json{{"format", "openmocap-rig"}, {"cameras", Json::array()}});
  expect_one_error_line(view("'" + (dir / "rig.json").string() + "'" + out), "not an openmocap solve result");

  Json s = test::tiny_solution(5);
  s["markers"][3] = Json::array();
  save_json(dir / "short.json", s);
  expect_one_error_line(view("'" + (dir / "short.json").string() + "'" + out), "'markers', frame 3");

  write_file_atomic(dir / "take.npz", "PK");
  expect_one_error_line(view("'" + (dir / "take.npz").string() + "'" + out), "not npz");

  save_json(dir / "ok.json", test::tiny_solution(5));
  expect_one_error_line(view("'" + (dir / "ok.json").string() + "'" + out + " --rig no_such_rig"), "no_such_rig");

  // A malformed body mesh: the file and the key; MakeHuman assets missing: the folder.
  Json m = test::tiny_solution(5);
  m["mesh"] = body_mesh_json(*make_body(BodyKind::Procedural)->build(),
                             m["joint_names"].get<std::vector<std::string>>(), "procedural");
  m["mesh"]["skin_weights"] = m["mesh"]["skin_weights"].get<std::string>().substr(4);
  save_json(dir / "bad_mesh.json", m);
  const auto r = view("'" + (dir / "bad_mesh.json").string() + "'" + out);
  expect_one_error_line(r, "bad_mesh.json");
  expect_one_error_line(r, "'mesh.skin_weights'");
  m.erase("mesh");
  m.erase("rotations");
  save_json(dir / "no_rot.json", m);
  expect_one_error_line(view("'" + (dir / "no_rot.json").string() + "'" + out + " --mesh procedural"),
                        "missing key 'rotations'");
  expect_one_error_line(view("'" + (dir / "ok.json").string() + "'" + out + " --mesh makehuman --makehuman '" +
                             (dir / "no_makehuman").string() + "'"),
                        "no_makehuman");
  EXPECT_FALSE(fs::exists(dir / "x.html"));
  fs::remove_all(dir);
}

TEST(ViewCli, LivePageHasTheUrlAndNoTake) {
  if (!viewer_bundle_available()) GTEST_SKIP() << "no viewer bundle in this build";
  const fs::path dir = test::temp_dir("view_cli_live");
  const auto r = view("--live ws://127.0.0.1:9764 --title 'Lab <1>' --out '" + (dir / "live.html").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json d = page_data(dir / "live.html");
  EXPECT_EQ(d["format"], "openmocap-viewer-live");
  EXPECT_EQ(d["url"], "ws://127.0.0.1:9764");
  EXPECT_EQ(d["title"], "Lab <1>");
  EXPECT_FALSE(d.contains("joints")) << "a live page carries no take";
  EXPECT_NE(read_file(dir / "live.html").find("<title>Lab &lt;1&gt;</title>"), std::string::npos);
  expect_one_error_line(view("--live http://127.0.0.1:9764 --out '" + (dir / "x.html").string() + "'"),
                        "not a WebSocket URL");
  expect_one_error_line(view("--live 'ws://a b' --out '" + (dir / "x.html").string() + "'"), "not a WebSocket URL");
  save_json(dir / "tiny.json", test::tiny_solution(3, 30.0));
  expect_one_error_line(view("'" + (dir / "tiny.json").string() + "' --live ws://127.0.0.1:1 --out '" +
                             (dir / "x.html").string() + "'"),
                        "not both");
  expect_one_error_line(view("--out '" + (dir / "x.html").string() + "'"), "RESULT file");
  EXPECT_FALSE(fs::exists(dir / "x.html"));
}

}  // namespace
}  // namespace omc
