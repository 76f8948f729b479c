#include "openmocap/stream/protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "openmocap/core/error.hpp"

namespace omc::stream {
namespace {

Labels sample_labels() {
  Labels m;
  m.session = 0xA1B2C3D4u;
  for (int i = 0; i < 53; ++i) m.labels.push_back("Subject:M" + std::to_string(i));
  return m;
}

// Dyadic sample values: exact in float whether or not the compiler contracts
// a * b + c into an FMA (-march=native), so the committed seed bytes match.
Frame sample_frame(PositionEncoding enc, int k = 53) {
  Frame m;
  m.session = 7;
  m.frame = 0x0123456789ABCDEFull;
  m.capture_time_ns = 987654321012345ull;
  m.encoding = enc;
  m.visible.resize(k);
  m.positions.resize(static_cast<std::size_t>(k) * 3);
  for (int i = 0; i < k; ++i) {
    m.visible[i] = (i % 3 != 1);
    for (int c = 0; c < 3; ++c) m.positions[i * 3 + c] = m.visible[i] ? 0.015625f * i + c - 0.5f : 0.0f;
  }
  return m;
}

Result sample_result() {
  Result m;
  m.session = 9;
  m.frame = 42;
  m.capture_time_ns = 123456789;
  m.server_latency_ns = 1500000;
  m.solve_ns = 1200000;
  m.flags = result_valid | result_out_of_order;
  m.num_visible = 37;
  for (int j = 0; j < 31; ++j) {
    for (int c = 0; c < 3; ++c) m.joints.push_back(0.125f * j + c);
    m.rotations.insert(m.rotations.end(), {1.0f, 0.0f, 0.0f, 0.0f});
  }
  for (int k = 0; k < 41; ++k)
    for (int c = 0; c < 3; ++c) m.markers.push_back(-0.25f * k + c);
  return m;
}

ModelInfo sample_info() {
  ModelInfo m;
  m.session = 3;
  m.matched = 40;
  m.joint_names = {"Hips", "Spine", "Head"};
  m.parents = {-1, 0, 1};
  for (int k = 0; k < 41; ++k) m.marker_names.push_back("K" + std::to_string(k));
  return m;
}

Stats sample_stats() {
  Stats m;
  m.session = 5;
  for (int i = 0; i < stat_count; ++i) m.counters[i] = 1000 + i;
  m.latency_p50_ns = 1;
  m.latency_p99_ns = 2;
  m.latency_max_ns = 3;
  return m;
}

std::vector<Message> all_samples() {
  return {sample_labels(),  sample_frame(PositionEncoding::visible_only), sample_frame(PositionEncoding::all_markers),
          sample_result(),  LabelsRequest{11}, sample_info(), StatsRequest{12}, sample_stats()};
}

std::vector<std::uint8_t> bytes_of(const Message& m) {
  std::vector<std::uint8_t> out;
  encode(m, out);
  return out;
}

void set_length(std::vector<std::uint8_t>& p) {
  const auto n = static_cast<std::uint16_t>(p.size());
  std::memcpy(p.data() + 6, &n, 2);
}

TEST(StreamProtocol, RoundTripEveryMessageType) {
  for (const Message& m : all_samples()) {
    const auto p = bytes_of(m);
    ASSERT_LE(p.size(), kMaxPacketSize);
    Message back;
    ASSERT_EQ(decode(p, back), DecodeError::ok) << "type index " << m.index();
    ASSERT_EQ(back.index(), m.index());
    EXPECT_EQ(bytes_of(back), p) << "re-encoding the decoded message gives other bytes, type index " << m.index();
  }
  // Field by field for the two that carry data.
  Message back;
  const Frame f = sample_frame(PositionEncoding::visible_only);
  ASSERT_EQ(decode(bytes_of(f), back), DecodeError::ok);
  const Frame& g = std::get<Frame>(back);
  EXPECT_EQ(g.session, f.session);
  EXPECT_EQ(g.frame, f.frame);
  EXPECT_EQ(g.capture_time_ns, f.capture_time_ns);
  EXPECT_EQ(g.visible, f.visible);
  EXPECT_EQ(g.positions, f.positions);
  const Result r = sample_result();
  ASSERT_EQ(decode(bytes_of(r), back), DecodeError::ok);
  const Result& s = std::get<Result>(back);
  EXPECT_EQ(s.frame, r.frame);
  EXPECT_EQ(s.capture_time_ns, r.capture_time_ns);
  EXPECT_EQ(s.server_latency_ns, r.server_latency_ns);
  EXPECT_EQ(s.solve_ns, r.solve_ns);
  EXPECT_EQ(s.flags, r.flags);
  EXPECT_EQ(s.num_visible, r.num_visible);
  EXPECT_EQ(s.joints, r.joints);
  EXPECT_EQ(s.rotations, r.rotations);
  EXPECT_EQ(s.markers, r.markers);
  ASSERT_EQ(decode(bytes_of(sample_labels()), back), DecodeError::ok);
  EXPECT_EQ(std::get<Labels>(back).labels, sample_labels().labels);
  EXPECT_EQ(std::get<Labels>(back).session, 0xA1B2C3D4u);
}

TEST(StreamProtocol, HiddenMarkersDecodeAsZeroWhateverWasSent) {
  Frame f = sample_frame(PositionEncoding::all_markers, 9);
  auto p = bytes_of(f);
  // Put NaN into hidden marker 1's slot on the wire: it is not data.
  const std::size_t at = kHeaderSize + 20 + 2 + 1 * 12;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(p.data() + at, &nan, 4);
  Message back;
  ASSERT_EQ(decode(p, back), DecodeError::ok);
  const Frame& g = std::get<Frame>(back);
  EXPECT_EQ(g.positions[3], 0.0f);
  EXPECT_EQ(g.visible[1], 0);
}

TEST(StreamProtocol, SizesFitOneEthernetDatagram) {
  EXPECT_EQ(bytes_of(sample_frame(PositionEncoding::all_markers, 53)).size(),
            frame_packet_size(53, 53, PositionEncoding::all_markers));
  EXPECT_LE(frame_packet_size(53, 53, PositionEncoding::all_markers), 1472u);
  EXPECT_EQ(bytes_of(sample_result()).size(), result_packet_size(31, 41));
  EXPECT_LE(result_packet_size(31, 41), 1472u);
  const Frame f = sample_frame(PositionEncoding::visible_only, 41);
  int vis = 0;
  for (auto v : f.visible) vis += v;
  EXPECT_EQ(bytes_of(f).size(), frame_packet_size(41, vis, PositionEncoding::visible_only));
}

TEST(StreamProtocol, EveryTruncationIsRejected) {
  for (const Message& m : all_samples()) {
    const auto p = bytes_of(m);
    for (std::size_t n = 0; n < p.size(); ++n) {
      std::vector<std::uint8_t> cut(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n));
      Message back;
      EXPECT_NE(decode(cut, back), DecodeError::ok) << "type " << m.index() << " cut to " << n;
      // The same cut with a consistent header length must fail on the body.
      if (n >= kHeaderSize) {
        set_length(cut);
        const DecodeError e = decode(cut, back);
        EXPECT_NE(e, DecodeError::ok) << "type " << m.index() << " cut to " << n;
        EXPECT_NE(e, DecodeError::length_mismatch);
      }
    }
  }
}

TEST(StreamProtocol, SpecificDefectsGiveTheirError) {
  Message back;
  auto p = bytes_of(sample_frame(PositionEncoding::visible_only));
  auto q = p;
  q[0] = 'X';
  EXPECT_EQ(decode(q, back), DecodeError::bad_magic);
  q = p;
  q[4] = 2;
  EXPECT_EQ(decode(q, back), DecodeError::bad_version);
  q = p;
  q[5] = 99;
  EXPECT_EQ(decode(q, back), DecodeError::unknown_type);
  q = p;
  q.push_back(0);
  EXPECT_EQ(decode(q, back), DecodeError::length_mismatch);
  set_length(q);
  EXPECT_EQ(decode(q, back), DecodeError::trailing_bytes);
  q.assign(kMaxPacketSize + 1, 0);
  EXPECT_EQ(decode(q, back), DecodeError::too_large);
  EXPECT_EQ(decode(std::vector<std::uint8_t>{}, back), DecodeError::too_short);
  // Marker count 0, encoding 7.
  q = p;
  q[kHeaderSize + 16] = 0;
  q[kHeaderSize + 17] = 0;
  EXPECT_EQ(decode(q, back), DecodeError::bad_count);
  q = p;
  q[kHeaderSize + 18] = 7;
  EXPECT_EQ(decode(q, back), DecodeError::bad_encoding);
  // 53 markers: the last mask byte has 5 used bits; set a padding bit.
  q = p;
  q[kHeaderSize + 20 + 6] |= 0x80;
  EXPECT_EQ(decode(q, back), DecodeError::bad_mask);
  // A visible marker's x = inf.
  q = p;
  const float inf = std::numeric_limits<float>::infinity();
  std::memcpy(q.data() + kHeaderSize + 20 + 7, &inf, 4);
  EXPECT_EQ(decode(q, back), DecodeError::non_finite);
  // A label with a NUL, an empty label.
  auto l = bytes_of(sample_labels());
  l[kHeaderSize + 3] = 0;
  EXPECT_EQ(decode(l, back), DecodeError::bad_label);
  l = bytes_of(sample_labels());
  l[kHeaderSize + 2] = 0;  // first label length
  EXPECT_EQ(decode(l, back), DecodeError::bad_label);
  // MODEL_INFO parent out of range.
  ModelInfo mi = sample_info();
  auto b = bytes_of(mi);
  const std::size_t parent_at = kHeaderSize + 6 + (1 + 4) + (1 + 5) + (1 + 4);
  const std::int16_t bad = 3;
  std::memcpy(b.data() + parent_at, &bad, 2);
  EXPECT_EQ(decode(b, back), DecodeError::bad_parent);
  for (int e = 0; e < kDecodeErrorCount; ++e) EXPECT_FALSE(to_string(static_cast<DecodeError>(e)).empty());
}

TEST(StreamProtocol, RandomCorruptionNeverCrashesAndHeaderDamageIsRejected) {
  std::mt19937 rng(1234);
  int accepted = 0, rejected = 0;
  for (const Message& m : all_samples()) {
    const auto p = bytes_of(m);
    for (int trial = 0; trial < 2000; ++trial) {
      auto q = p;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int i = 0; i < flips; ++i) q[rng() % q.size()] ^= static_cast<std::uint8_t>(1 + rng() % 255);
      Message back;
      const DecodeError e = decode(q, back);
      if (e == DecodeError::ok) {
        ++accepted;
        // Whatever was accepted is a well-formed message again.
        std::vector<std::uint8_t> again;
        ASSERT_NO_THROW(encode(back, again));
        Message twice;
        EXPECT_EQ(decode(again, twice), DecodeError::ok);
      } else {
        ++rejected;
      }
    }
    // Damage confined to the header's magic/version/length bytes is always caught.
    for (int pos : {0, 1, 2, 3, 4, 6, 7}) {
      auto q = p;
      q[pos] ^= 0x5A;
      Message back;
      EXPECT_NE(decode(q, back), DecodeError::ok) << "header byte " << pos;
    }
  }
  EXPECT_GT(rejected, 0);
  EXPECT_GT(accepted, 0);  // flips inside float data stay valid messages
}

TEST(StreamProtocol, EncoderRefusesWhatTheDecoderWouldReject) {
  std::vector<std::uint8_t> out;
  Frame f = sample_frame(PositionEncoding::visible_only, 4);
  f.positions[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(encode(f, out), Error);
  f = sample_frame(PositionEncoding::visible_only, 4);
  f.positions.pop_back();
  EXPECT_THROW(encode(f, out), Error);
  EXPECT_THROW(encode(sample_frame(PositionEncoding::visible_only, kMaxMarkers + 1), out), Error);
  Labels l;
  l.labels = {std::string(kMaxLabelLength + 1, 'a')};
  EXPECT_THROW(encode(l, out), Error);
  l.labels = {""};
  EXPECT_THROW(encode(l, out), Error);
  l.labels.clear();
  EXPECT_THROW(encode(l, out), Error);
  // 256 labels of 64 bytes: over the packet limit.
  l.labels.assign(kMaxMarkers, std::string(kMaxLabelLength, 'b'));
  EXPECT_THROW(encode(l, out), Error);
}

}  // namespace
}  // namespace omc::stream

// The fuzzer's seeds (fuzz/seeds/fuzz_stream_decoder) are datagrams of this
// encoder; they must keep decoding. OMC_WRITE_STREAM_SEEDS=1 rewrites them.
#include <cstdlib>
#include <fstream>

#include "openmocap/core/file.hpp"
#include "test_data.hpp"

namespace omc::stream {
namespace {

TEST(StreamProtocol, FuzzSeedsAreValidDatagrams) {
  const auto dir = test::source_dir() / "fuzz" / "seeds" / "fuzz_stream_decoder";
  const std::vector<std::pair<std::string, Message>> seeds = {
      {"labels.bin", sample_labels()},
      {"frame_visible.bin", sample_frame(PositionEncoding::visible_only, 41)},
      {"result.bin", sample_result()},
  };
  if (const char* w = std::getenv("OMC_WRITE_STREAM_SEEDS"); w && std::string(w) == "1") {
    std::filesystem::create_directories(dir);
    for (const auto& [name, m] : seeds) {
      const auto p = bytes_of(m);
      write_file_atomic(dir / name, std::string_view(reinterpret_cast<const char*>(p.data()), p.size()));
    }
  }
  for (const auto& [name, m] : seeds) {
    ASSERT_TRUE(std::filesystem::exists(dir / name)) << dir / name;
    const std::string s = read_file(dir / name);
    EXPECT_EQ(std::vector<std::uint8_t>(s.begin(), s.end()), bytes_of(m)) << name;
    Message back;
    EXPECT_EQ(decode(std::span(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()), back), DecodeError::ok);
  }
}

}  // namespace
}  // namespace omc::stream
