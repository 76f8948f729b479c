// Label mapping: prefixes, case, aliases, unlabelled points, map files,
// duplicates, layout fitting (incl. the shipped example map and the real
// HDM05 / SFU label sets).
#include "openmocap/markers/label_map.hpp"

#include <gtest/gtest.h>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/markers/marker_layout.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

TEST(LabelMap, PrefixCaseAndUnlabelled) {
  EXPECT_EQ(strip_subject_prefix("Daniel:LFHD"), "LFHD");
  EXPECT_EQ(strip_subject_prefix(" a:b:RTOE "), "RTOE");
  for (const char* s : {"", "*0", "*12", "C_1", "uname*3", "Unlabeled 1043", "Daniel:*2", "  "})
    EXPECT_TRUE(is_unlabelled_point(s)) << s;
  for (const char* s : {"LFHD", "C7", "RBAC-1", "*x", "C_A", "Unlabeledfoo"}) EXPECT_FALSE(is_unlabelled_point(s)) << s;
  const std::vector<std::string> layout = {"LFHD", "RFHD", "C7", "T10", "RBAC"};
  const LabelMap m = map_labels({"*0", "Daniel:rfhd", "Daniel:LFHD", "T10", "RBAC-1", "", "C_3"}, layout);
  EXPECT_EQ(m.input_of_model, (std::vector<int>{2, 1, -1, 3, -1}));
  EXPECT_EQ(m.how, (std::vector<std::string>{"prefix", "case", "", "exact", ""}));
  EXPECT_EQ(m.missing, (std::vector<std::string>{"C7", "RBAC"}));
  EXPECT_EQ(m.unknown, (std::vector<std::string>{"RBAC-1"}));
  EXPECT_EQ(m.unlabelled, (std::vector<std::string>{"*0", "", "C_3"}));
  EXPECT_EQ(m.extra, (std::vector<std::string>{"*0", "RBAC-1", "", "C_3"}));
  EXPECT_EQ(m.matched(), 3);
}

TEST(LabelMap, VendorAliases) {
  const MarkerLayout cmu = MarkerLayout::builtin("cmu41");
  const LabelMap m = map_labels({"S:LASI", "S:RASI", "S:LPSI", "S:RPSI", "S:RBAK", "S:LTIB", "S:LHEL"}, cmu.names());
  EXPECT_EQ(m.matched(), 7);
  EXPECT_EQ(m.input_of_model[*cmu.find("LFWT")], 0);
  EXPECT_EQ(m.input_of_model[*cmu.find("RBAC")], 4);
  EXPECT_EQ(m.input_of_model[*cmu.find("LHEE")], 6);
  EXPECT_EQ(m.how[*cmu.find("LSHN")], "alias LTIB");
  // Every alias targets a marker of a shipped layout and is not itself one of its markers.
  for (const auto& a : builtin_label_aliases()) {
    bool target = false;
    for (const auto& n : MarkerLayout::builtin_names()) {
      const MarkerLayout l = MarkerLayout::builtin(n);
      if (l.find(a.marker)) {
        target = true;
        EXPECT_FALSE(l.find(a.alias)) << a.alias << " is a marker of " << n;
      }
    }
    EXPECT_TRUE(target) << a.alias;
  }
  // Aliases off: unknown.
  LabelMapOptions o;
  o.aliases = false;
  EXPECT_EQ(map_labels({"LASI"}, cmu.names(), o).unknown, (std::vector<std::string>{"LASI"}));
}

TEST(LabelMap, DuplicatesNameBoth) {
  const std::vector<std::string> layout = {"LFHD", "RFHD", "LFWT"};
  auto expect_dup = [&](const std::vector<std::string>& in, const std::string& a, const std::string& b) {
    try {
      map_labels(in, layout, {nullptr, true, "two.c3d"});
      FAIL() << "expected a duplicate error";
    } catch (const Error& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("\"" + a + "\""), std::string::npos) << w;
      EXPECT_NE(w.find("\"" + b + "\""), std::string::npos) << w;
      EXPECT_NE(w.find("two.c3d"), std::string::npos) << w;
    }
  };
  expect_dup({"Daniel:LFHD", "meinard:LFHD"}, "Daniel:LFHD", "meinard:LFHD");
  expect_dup({"LFWT", "RFHD", "LASI"}, "LFWT", "LASI");
  expect_dup({"lfhd", "LFHD"}, "lfhd", "LFHD");
}

TEST(LabelMap, MapFileMapsIgnoresAndValidates) {
  const fs::path dir = test::temp_dir("label_map");
  write_file_atomic(dir / "m.json",
             R"({"layout": "toy", "map": {"Bob:HeadL": "LFHD", "HEADR": "RFHD"}, "ignore": ["LFHD", "junk"]})");
  const LabelMapFile f = load_label_map(dir / "m.json");
  EXPECT_EQ(f.layout, "toy");
  ASSERT_EQ(f.map.size(), 2u);
  const std::vector<std::string> layout = {"LFHD", "RFHD", "C7"};
  LabelMapOptions o;
  o.file = &f;
  // "Bob:HeadL" by full label, "Bob:headr" by stripped label case-insensitively;
  // the take's own LFHD is ignored (else it would collide with the mapped one).
  const LabelMap m = map_labels({"Bob:LFHD", "Bob:HeadL", "Bob:headr", "Bob:C7", "Bob:junk", "Bob:what"}, layout, o);
  EXPECT_EQ(m.input_of_model, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(m.how, (std::vector<std::string>{"map", "map", "prefix"}));
  EXPECT_EQ(m.ignored, (std::vector<std::string>{"Bob:LFHD", "Bob:junk"}));
  EXPECT_EQ(m.unknown, (std::vector<std::string>{"Bob:what"}));
  // Bad files: each error names the file and the key.
  auto bad = [&](const std::string& text, const std::string& what) {
    write_file_atomic(dir / "bad.json", text);
    try {
      const LabelMapFile b = load_label_map(dir / "bad.json");
      LabelMapOptions ob;
      ob.file = &b;
      map_labels({"X"}, layout, ob);
      FAIL() << "expected an error for " << text;
    } catch (const Error& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("bad.json"), std::string::npos) << w;
      EXPECT_NE(w.find(what), std::string::npos) << w;
    }
  };
  bad(R"({"map": {}})", "layout");
  bad(R"({"layout": "toy", "map": {"A": 3}})", "map[\"A\"]");
  bad(R"({"layout": "toy", "map": {"A": "NOPE"}})", "NOPE");
  bad(R"({"layout": "toy", "ignore": "A"})", "ignore");
  bad(R"({"layout": "toy", "mapp": {}})", "mapp");
  bad(R"([1, 2)", "bad.json");
}

TEST(LabelMap, ShippedExampleMapLoads) {
  const LabelMapFile f = load_label_map(test::source_dir() / "assets" / "labelmaps" / "plugingait_to_cmu41.json");
  EXPECT_EQ(f.layout, "cmu41");
  const MarkerLayout cmu = MarkerLayout::builtin("cmu41");
  for (const auto& [from, to] : f.map) EXPECT_TRUE(cmu.find(to)) << to;
  LabelMapOptions o;
  o.file = &f;
  const LabelMap m = map_labels({"P:LASI", "P:LFOREARM", "P:LKNEM"}, cmu.names(), o);
  EXPECT_EQ(m.input_of_model[*cmu.find("LFRM")], 1);
  EXPECT_EQ(m.ignored, (std::vector<std::string>{"P:LKNEM"}));
}

TEST(LabelMap, SfuLabelsFitSfu53) {
  // SFU labels fit sfu53 completely and cmu41 only partly.
  std::vector<std::string> sfu;
  for (const auto& n : MarkerLayout::builtin("sfu53").names()) sfu.push_back("Subject0005:" + n);
  const auto sf = fit_builtin_layouts(sfu);
  EXPECT_EQ(sf[0].layout, "sfu53");
  EXPECT_EQ(sf[0].matched, 53);
  EXPECT_EQ(sf[1].layout, "cmu41");
  EXPECT_LT(sf[1].matched, 41);
  std::vector<std::string> cmu;
  for (const auto& n : MarkerLayout::builtin("cmu41").names()) cmu.push_back("Daniel:" + n);
  cmu.push_back("*0");
  EXPECT_EQ(fit_builtin_layouts(cmu)[0].layout, "cmu41");
  EXPECT_EQ(fit_builtin_layouts(cmu)[0].matched, 41);
}

}  // namespace
}  // namespace omc
