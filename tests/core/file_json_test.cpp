#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

TEST(Error, FormatsLocation) {
  EXPECT_STREQ(Error::at_line("a.bvh", 12, "expected 3 numbers").what(), "a.bvh:12: expected 3 numbers");
  EXPECT_STREQ(Error::at_offset("b.c3d", 512, "bad group").what(), "b.c3d: at byte 512: bad group");
  auto e = Error::in_file("c.json", "missing");
  EXPECT_EQ(e.file(), "c.json");
  EXPECT_FALSE(e.line().has_value());
}

TEST(File, MissingFileNamesIt) {
  try {
    read_file("/nonexistent/dir/x.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.txt"), std::string::npos);
  }
}

TEST(File, AtomicWriteAndGzipRead) {
  auto dir = test::temp_dir("file");
  write_file_atomic(dir / "a.txt", "hello\nworld\r\n");
  EXPECT_EQ(read_file(dir / "a.txt"), "hello\nworld\r\n");
  auto lines = split_lines(read_file(dir / "a.txt"));
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1], "world");
  // gzip round trip through zlib's own writer.
  gzFile gz = gzopen((dir / "b.txt.gz").c_str(), "wb");
  gzputs(gz, "compressed text");
  gzclose(gz);
  EXPECT_EQ(read_file(dir / "b.txt.gz"), "compressed text");
}

TEST(File, TruncatedGzipIsAnError) {
  auto dir = test::temp_dir("gz");
  gzFile gz = gzopen((dir / "c.gz").c_str(), "wb");
  for (int i = 0; i < 1000; ++i) gzputs(gz, "some repeated line of text that compresses\n");
  gzclose(gz);
  std::ifstream in(dir / "c.gz", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(in)), {});
  write_file_atomic(dir / "d.gz", all.substr(0, all.size() / 2));
  EXPECT_THROW(read_file(dir / "d.gz"), Error);
}

TEST(Json, ErrorsNameFileAndLine) {
  auto dir = test::temp_dir("json");
  write_file_atomic(dir / "bad.json", "{\n  \"a\": 1,\n  \"b\": [1, 2,\n}\n");
  try {
    load_json(dir / "bad.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json:4"), std::string::npos) << e.what();
  }
  save_json(dir / "good.json", Json{{"x", 2}});
  auto j = load_json(dir / "good.json");
  EXPECT_EQ(json_get<int>(j, "x", "good.json"), 2);
  EXPECT_THROW(json_get<int>(j, "y", "good.json"), Error);
  EXPECT_THROW(json_get<std::string>(j, "x", "good.json"), Error);
}

}  // namespace
}  // namespace omc
