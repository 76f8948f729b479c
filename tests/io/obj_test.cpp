#include "openmocap/io/obj.hpp"

#include <gtest/gtest.h>

#include "openmocap/core/error.hpp"
#include "test_data.hpp"

using omc::parse_obj;

TEST(Obj, QuadsBecomeTwoTrianglesAndFormsParse) {
  const char* text =
      "# comment\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "vn 0 0 1\n"
      "o thing\ns off\n"
      "g first\n"
      "f 1/1/1 2/2/1 3/3/1 4/4/1\n"
      "g second\n"
      "f 1//1 2//1 3//1\r\n"
      "f 1/1 3/3 4/4\n"
      "g first\n"
      "f -4 -3 -2\n";
  auto m = parse_obj(text);
  ASSERT_EQ(m.positions.size(), 4u);
  EXPECT_EQ(m.texcoords.size(), 4u);
  EXPECT_EQ(m.normals.size(), 1u);
  EXPECT_EQ(m.face_count, 4);
  ASSERT_EQ(m.triangles.size(), 5u);
  EXPECT_EQ(m.triangles[0].v, (std::array<int, 3>{0, 1, 2}));
  EXPECT_EQ(m.triangles[1].v, (std::array<int, 3>{0, 2, 3}));
  EXPECT_EQ(m.triangles[1].vt, (std::array<int, 3>{0, 2, 3}));
  EXPECT_EQ(m.triangles[1].vn, (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(m.triangles[2].vt, (std::array<int, 3>{-1, -1, -1}));
  EXPECT_EQ(m.triangles[3].vn, (std::array<int, 3>{-1, -1, -1}));
  EXPECT_EQ(m.triangles[4].v, (std::array<int, 3>{0, 1, 2}));
  ASSERT_EQ(m.groups.size(), 3u);
  EXPECT_EQ(m.find_group("first"), 1);
  EXPECT_EQ(m.triangles[4].group, 1);
  EXPECT_EQ(m.triangles[2].group, 2);
  EXPECT_EQ(m.group_vertices(2), (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(m.find_group("nope"), -1);
}

TEST(Obj, ErrorsNameTheLine) {
  auto expect_line = [](const char* text, int line) {
    try {
      parse_obj(text, "x.obj");
      FAIL() << "no error for: " << text;
    } catch (const omc::Error& e) {
      EXPECT_EQ(e.file(), "x.obj");
      ASSERT_TRUE(e.line().has_value()) << e.what();
      EXPECT_EQ(*e.line(), line) << e.what();
    }
  };
  expect_line("v 0 0 0\nv 1 0\n", 2);
  expect_line("v 0 0 0\nv 1 0 x\n", 2);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2\n", 5);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", 4);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2 3\n", 4);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//2 2 3\n", 5);
  expect_line("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n", 4);
}

TEST(Obj, ReadsMakeHumanBaseMesh) {
  OMC_REQUIRE_DATA();
  auto m = omc::read_obj(omc::test::data_path("body/makehuman/mesh/base.obj.gz"));
  EXPECT_EQ(m.positions.size(), 19158u);
  EXPECT_EQ(m.face_count, 18486);
  EXPECT_EQ(m.triangles.size(), 2u * 18486u);
  EXPECT_EQ(m.groups.size(), 140u);  // 139 names + "default"
  int body = m.find_group("body");
  ASSERT_GE(body, 0);
  auto bv = m.group_vertices(body);
  EXPECT_EQ(bv.size(), 13380u);
  EXPECT_EQ(bv.front(), 0);
  EXPECT_EQ(bv.back(), 13379);
  EXPECT_THROW(omc::read_obj("/nonexistent/x.obj"), omc::Error);
}
