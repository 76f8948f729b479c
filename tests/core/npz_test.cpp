#include "openmocap/core/npz.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

TEST(Npy, DecodesHandWrittenNumpyLayout) {
  // Built byte by byte from the documented .npy v1.0 layout, exactly as
  // numpy writes np.array([[1.5, -2], [3, 4.25]], dtype='<f4').
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }";
  header.append((64 - (10 + header.size() + 1) % 64) % 64, ' ');
  header += '\n';
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8);
  bytes.push_back(static_cast<char>(header.size() & 0xFF));
  bytes.push_back(static_cast<char>(header.size() >> 8));
  bytes += header;
  float values[4] = {1.5f, -2.f, 3.f, 4.25f};
  bytes.append(reinterpret_cast<const char*>(values), sizeof(values));
  ASSERT_EQ((10 + header.size()) % 64, 0u);
  NpyArray a = decode_npy(bytes, "hand.npy");
  EXPECT_EQ(a.dtype, "<f4");
  EXPECT_EQ(a.shape, (std::vector<size_t>{2, 2}));
  EXPECT_EQ(a.to_floats(), (std::vector<float>{1.5f, -2.f, 3.f, 4.25f}));
  // Our encoder writes the same bytes numpy does.
  EXPECT_EQ(encode_npy(a), bytes);
}

TEST(Npy, StringsScalarsAndErrors) {
  auto s = NpyArray::from_strings({3}, {"Hips", "LeftUpLeg", "é"});
  EXPECT_EQ(s.dtype, "<U9");
  EXPECT_EQ(decode_npy(encode_npy(s), "s").to_strings(), (std::vector<std::string>{"Hips", "LeftUpLeg", "é"}));
  auto sc = decode_npy(encode_npy(NpyArray::scalar(120.f)), "f");
  EXPECT_TRUE(sc.shape.empty());
  EXPECT_EQ(sc.to_floats(), std::vector<float>{120.f});
  std::string enc = encode_npy(NpyArray::from_floats({4}, std::vector<float>{1, 2, 3, 4}.data()));
  EXPECT_THROW(decode_npy(enc.substr(0, enc.size() - 3), "t.npy"), Error);
  EXPECT_THROW(decode_npy("garbage", "g.npy"), Error);
}

TEST(Npz, RoundTripCompressedAndStored) {
  NpzArchive a;
  std::vector<float> m(2 * 3 * 3);
  for (size_t i = 0; i < m.size(); ++i) m[i] = 0.25f * i;
  a["M1"] = NpyArray::from_floats({2, 3, 3}, m.data());
  std::vector<int32_t> parents = {-1, 0, 1};
  a["parents"] = NpyArray::from_int32({3}, parents.data());
  a["fps"] = NpyArray::scalar(120.f);
  auto dir = test::temp_dir("npz");
  for (bool compress : {true, false}) {
    write_npz(dir / "x.npz", a, compress);
    auto b = read_npz(dir / "x.npz");
    ASSERT_EQ(b.size(), 3u);
    EXPECT_EQ(b["M1"].shape, (std::vector<size_t>{2, 3, 3}));
    EXPECT_EQ(b["M1"].to_floats(), m);
    EXPECT_EQ(b["parents"].to_ints(), (std::vector<int64_t>{-1, 0, 1}));
    EXPECT_EQ(b["fps"].to_floats()[0], 120.f);
  }
  // Truncation anywhere is an error naming the file, never a crash.
  std::string bytes = read_file(dir / "x.npz");
  for (size_t cut = 0; cut < bytes.size(); cut += 7) {
    try {
      parse_npz(std::string_view(bytes).substr(0, cut), "cut.npz");
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut.npz"), std::string::npos);
    }
  }
}

TEST(Npz, ReadsTheOfficialOpenMoCapTestCase) {
  OMC_REQUIRE_DATA();
  auto z = read_npz(test::data_path("openmocap-official/78_78_33_poses_0.npz"));
  EXPECT_EQ(z.at("M1").shape, (std::vector<size_t>{229, 56, 3}));
  EXPECT_EQ(z.at("J_R").shape, (std::vector<size_t>{229, 24, 3, 3}));
  EXPECT_EQ(z.at("Marker").dtype, "<f8");
  EXPECT_EQ(z.at("person_idx").shape.size(), 0u);
  // README: 11.6% of marker samples occluded (encoded as (0,0,0) in M1).
  auto m1 = z.at("M1").to_floats();
  size_t occluded = 0;
  for (size_t i = 0; i < m1.size(); i += 3) occluded += (m1[i] == 0 && m1[i + 1] == 0 && m1[i + 2] == 0);
  EXPECT_NEAR(static_cast<double>(occluded) / (229 * 56), 0.116, 0.001);
  // Joint rotations are rotation matrices.
  auto r = z.at("J_R").to_doubles();
  double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) + r[2] * (r[3] * r[7] - r[4] * r[6]);
  EXPECT_NEAR(det, 1.0, 1e-4);
}

}  // namespace
}  // namespace omc
