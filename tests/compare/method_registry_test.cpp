// --solvers entries: KIND[@TAG][=ARG], the registry's kinds, and one clear
// error for an unknown kind, a label given twice or a missing model folder.
#include "openmocap/compare/method_registry.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <set>

#include "openmocap/core/error.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(MethodRegistry, EntriesParseIntoKindLabelAndArgument) {
  MethodSpec s = parse_method_spec("openmocap");
  EXPECT_EQ(s.kind, "openmocap");
  EXPECT_EQ(s.label, "openmocap");
  EXPECT_TRUE(s.arg.empty());
  s = parse_method_spec("denoiser@t12=/work/train-runs/t12-denoiser/model");
  EXPECT_EQ(s.kind, "denoiser");
  EXPECT_EQ(s.label, "denoiser@t12");
  EXPECT_EQ(s.arg, "/work/train-runs/t12-denoiser/model");
  s = parse_method_spec("ik-gt=models/a=b");  // only the first '=' splits
  EXPECT_EQ(s.arg, "models/a=b");
}

TEST(MethodRegistry, EveryKindIsListedOnceWithItsTable) {
  std::set<std::string> names;
  for (const auto& k : method_kinds()) {
    EXPECT_TRUE(names.insert(k.name).second) << k.name;
    EXPECT_FALSE(k.description.empty()) << k.name;
    EXPECT_TRUE(k.make) << k.name;
  }
  for (const char* n : {"openmocap", "denoiser", "no-chain", "coupled", "ik-gt", "ik-markers", "neighbour-fill", "hybrid"})
    EXPECT_TRUE(names.count(n)) << n;
  EXPECT_EQ(find_method_kind("no-chain", "x").group, "ablation");
  EXPECT_EQ(find_method_kind("coupled", "x").group, "ablation");
  EXPECT_EQ(find_method_kind("openmocap", "x").group, "reference");
  EXPECT_TRUE(find_method_kind("ik-gt", "x").sequential);
  EXPECT_FALSE(find_method_kind("denoiser", "x").sequential);
  EXPECT_TRUE(find_method_kind("hybrid", "x").sequential);
  EXPECT_TRUE(find_method_kind("neighbour-fill", "x").sequential);
}

// The methods calibrated from our body's ground truth, and only those, say
// so (compare --real-take skips them: real_take_test.cpp).
TEST(MethodRegistry, NeedsGroundTruthExactlyForIkGtAndHybrid) {
  std::set<std::string> flagged;
  for (const auto& k : method_kinds())
    if (k.needs_ground_truth) flagged.insert(k.name);
  EXPECT_EQ(flagged, (std::set<std::string>{"ik-gt", "hybrid"}));
}

TEST(MethodRegistry, BadEntriesGiveOneClearError) {
  std::string e = error_of([] { parse_method_spec("mosh++=x"); });
  EXPECT_NE(e.find("unknown method 'mosh++'"), std::string::npos) << e;
  EXPECT_NE(e.find("ik-markers"), std::string::npos) << e;  // lists the known ones
  EXPECT_NE(error_of([] { parse_method_spec("openmocap="); }).find("empty argument"), std::string::npos);
  EXPECT_NE(error_of([] { parse_method_spec("openmocap@=x"); }).find("bad --solvers entry"), std::string::npos);
  EXPECT_NE(error_of([] { parse_method_spec("=x"); }).find("bad --solvers entry"), std::string::npos);
  e = error_of([] { parse_method_specs({"openmocap", "openmocap=other"}); });
  EXPECT_NE(e.find("given twice"), std::string::npos) << e;
  EXPECT_NO_THROW(parse_method_specs({"openmocap", "openmocap@b=other"}));
  EXPECT_THROW(parse_method_specs({}), Error);
}

TEST(MethodRegistry, MissingModelFolderIsNamed) {
  const auto dir = test::temp_dir("compare_no_model") / "nothing";
  const std::string e = error_of([&] { make_method(parse_method_spec("denoiser=" + dir.string()), MethodSettings{}); });
  EXPECT_NE(e.find(dir.string()), std::string::npos) << e;
  EXPECT_NE(e.find("no model here"), std::string::npos) << e;
  // A learned baseline has no default model.
  EXPECT_NE(error_of([] { make_method(parse_method_spec("coupled"), MethodSettings{}); }).find("needs a model folder"),
            std::string::npos);
}

TEST(MethodRegistry, TheShippedModelLoadsAsSolverAndAsIkTemplate) {
  MethodSettings s;
  s.default_model = test::source_dir() / "models" / "default";
  auto net = make_method(parse_method_spec("openmocap"), s);
  EXPECT_EQ(net->config().num_markers(), 41);
  EXPECT_EQ(net->info()["arch"], "openmocap");
  auto ik = make_method(parse_method_spec("ik-markers"), s);
  EXPECT_EQ(ik->config().joint_names, net->config().joint_names);
  EXPECT_EQ(ik->info()["calibration"], "markers");
  // The solver's card is not a denoiser's.
  const std::string e = error_of([&] { make_method(parse_method_spec("denoiser=" + s.default_model.string()), s); });
  EXPECT_NE(e.find("architecture 'denoiser'"), std::string::npos) << e;
  EXPECT_NE(e.find("model.json"), std::string::npos) << e;
}

}  // namespace
}  // namespace omc
