// openmocap stats: JSON keys, SVG plot, folders, KL against a reference, and
// one clear error for bad input.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "openmocap/core/file.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

test::CommandResult stats(const std::string& args) {
  return test::run_command(quote(test::cli_path()) + " stats " + args);
}

TEST(CliStats, SfuTakesJsonAndPlot) {
  OMC_REQUIRE_DATA();
  auto dir = test::temp_dir("cli_stats");
  auto out = dir / "sfu.json", svg = dir / "sfu.svg";
  auto r = stats(quote(test::data_path("markers/real/sfu/0005_Jogging001.txt")) + " " +
                 quote(test::data_path("markers/real/sfu/0005_JumpRope001.txt")) + " --json " + quote(out) +
                 " --plot " + quote(svg));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json j = json::parse(read_file(out));
  for (const char* key : {"markers", "occlusion_probability", "gap_histogram", "frames", "mean_gap_frames"})
    ASSERT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["markers"].size(), 53u);
  EXPECT_EQ(j["occlusion_probability"].size(), 53u);
  EXPECT_EQ(j["frames"], 1377 + 953);
  EXPECT_EQ(j["missing_samples"], 2115 + 1466);
  EXPECT_EQ(j["total_gaps"], 361 + 156);
  EXPECT_NEAR(j["mean_gap_frames"].get<double>(), (2115.0 + 1466.0) / (361 + 156), 1e-9);
  auto bins = j["gap_histogram"]["bins"];
  ASSERT_EQ(bins.size(), 6u);
  EXPECT_EQ(bins[0]["count"], 152 + 35);
  EXPECT_EQ(bins[3]["count"], 56 + 42);
  EXPECT_EQ(j["gap_histogram"]["lengths"]["1"], 152 + 35);
  std::string s = read_file(svg);
  EXPECT_NE(s.find("<svg"), std::string::npos);
  EXPECT_NE(s.find("</svg>"), std::string::npos);
  EXPECT_NE(s.find("class=\"bar\""), std::string::npos);
  EXPECT_NE(s.find("ARIEL"), std::string::npos);
}

TEST(CliStats, FolderOfC3dAndKlAgainstReference) {
  OMC_REQUIRE_DATA();
  auto dir = test::temp_dir("cli_stats_kl");
  auto ref = dir / "ref.json";
  ASSERT_EQ(stats(quote(test::data_path("markers/real/sfu")) + " --json " + quote(ref)).exit_code, 0);
  // The folder holds the two exports and MARKERS53.tsv (skipped).
  json rj = json::parse(read_file(ref));
  EXPECT_EQ(rj["takes"], 2);
  // Against itself: KL 0; against CMU 01_01 (names matched without the
  // "Subject0005:" prefix): > 0.
  auto self = dir / "self.json";
  auto r = stats(quote(test::data_path("markers/real/sfu")) + " --reference " + quote(ref) + " --json " + quote(self));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_DOUBLE_EQ(json::parse(read_file(self))["kl"]["combined"].get<double>(), 0.0);
  auto cmu = dir / "cmu.json";
  r = stats(quote(test::data_path("markers/real/cmu/01_01.c3d")) + " --reference " + quote(ref) + " --json " +
            quote(cmu) + " --plot " + quote(dir / "cmu.svg"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json c = json::parse(read_file(cmu));
  EXPECT_GT(c["kl"]["combined"].get<double>(), 0.0);
  EXPECT_GE(c["kl"]["matched_markers"].get<int>(), 20);  // 26: the CMU and SFU marker sets overlap
  EXPECT_EQ(c["gap_filled_samples"], 1160);
  EXPECT_NE(read_file(dir / "cmu.svg").find("reference"), std::string::npos);
}

TEST(CliStats, BadInputIsOneClearError) {
  auto dir = test::temp_dir("cli_stats_bad");
  auto r = stats(quote(dir / "missing.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("error:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("missing.c3d"), std::string::npos) << r.output;
  write_file_atomic(dir / "bad.c3d", "not a c3d file at all");
  r = stats(quote(dir / "bad.c3d"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad.c3d"), std::string::npos) << r.output;
  write_file_atomic(dir / "motion.bvh", "HIERARCHY\n");
  r = stats(quote(dir / "motion.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("unsupported"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace omc
