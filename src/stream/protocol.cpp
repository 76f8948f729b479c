#include "openmocap/stream/protocol.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>

#include "openmocap/core/error.hpp"

namespace omc::stream {

static_assert(std::endian::native == std::endian::little, "the wire format is little-endian; add byte swaps");

std::string_view to_string(MessageType type) {
  switch (type) {
    case MessageType::labels: return "LABELS";
    case MessageType::frame: return "FRAME";
    case MessageType::result: return "RESULT";
    case MessageType::labels_request: return "LABELS_REQUEST";
    case MessageType::model_info: return "MODEL_INFO";
    case MessageType::stats_request: return "STATS_REQUEST";
    case MessageType::stats: return "STATS";
  }
  return "UNKNOWN";
}

std::string_view stat_name(int index) {
  static constexpr std::string_view names[stat_count] = {
      "received", "solved",  "results_sent", "invalid", "out_of_order", "late",    "duplicate",
      "skipped",  "malformed", "no_labels",  "layout_mismatch", "ignored", "control", "send_errors"};
  return index >= 0 && index < stat_count ? names[index] : "unknown";
}

std::string_view to_string(DecodeError error) {
  switch (error) {
    case DecodeError::ok: return "ok";
    case DecodeError::too_short: return "shorter than the 12-byte header";
    case DecodeError::too_large: return "longer than the maximum packet size";
    case DecodeError::bad_magic: return "bad magic (not OMCS)";
    case DecodeError::bad_version: return "unsupported protocol version";
    case DecodeError::unknown_type: return "unknown message type";
    case DecodeError::length_mismatch: return "header length differs from the datagram length";
    case DecodeError::truncated: return "body truncated";
    case DecodeError::trailing_bytes: return "trailing bytes after the message";
    case DecodeError::bad_count: return "marker/joint/label count out of range";
    case DecodeError::bad_label: return "empty, over-long or NUL-containing name";
    case DecodeError::bad_mask: return "visibility mask bits set beyond the marker count";
    case DecodeError::bad_encoding: return "unknown position encoding";
    case DecodeError::non_finite: return "non-finite number";
    case DecodeError::bad_parent: return "parent index out of range";
  }
  return "unknown error";
}

namespace {

constexpr std::size_t mask_bytes(int k) { return (static_cast<std::size_t>(k) + 7) / 8; }

// ---- writing --------------------------------------------------------------

class Writer {
 public:
  Writer(std::vector<std::uint8_t>& out, MessageType type, std::uint32_t session) : out_(out) {
    out_.clear();
    out_.insert(out_.end(), kMagic.begin(), kMagic.end());
    u8(kVersion);
    u8(static_cast<std::uint8_t>(type));
    u16(0);  // length, patched by finish()
    u32(session);
  }
  template <class T>
  void put(T v) {
    const auto at = out_.size();
    out_.resize(at + sizeof(T));
    std::memcpy(out_.data() + at, &v, sizeof(T));
  }
  void u8(std::uint8_t v) { put(v); }
  void u16(std::uint16_t v) { put(v); }
  void u32(std::uint32_t v) { put(v); }
  void u64(std::uint64_t v) { put(v); }
  void floats(const float* p, std::size_t n) {
    const auto at = out_.size();
    out_.resize(at + n * sizeof(float));
    if (n) std::memcpy(out_.data() + at, p, n * sizeof(float));
  }
  void name(const std::string& s, const char* what) {
    if (s.empty() || s.size() > kMaxLabelLength || s.find('\0') != std::string::npos)
      throw Error(fmt::format("stream: {} '{}' must be 1..{} bytes without NUL", what, s, kMaxLabelLength));
    u8(static_cast<std::uint8_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }
  void finish() {
    if (out_.size() > kMaxPacketSize)
      throw Error(fmt::format("stream: a {}-byte message exceeds the {}-byte packet limit", out_.size(),
                              kMaxPacketSize));
    const auto n = static_cast<std::uint16_t>(out_.size());
    std::memcpy(out_.data() + 6, &n, 2);
  }

 private:
  std::vector<std::uint8_t>& out_;
};

void check_count(std::size_t n, int limit, const char* what) {
  if (n == 0 || n > static_cast<std::size_t>(limit))
    throw Error(fmt::format("stream: {} count {} out of range 1..{}", what, n, limit));
}

// ---- reading: every accessor checks the remaining length first -------------

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> d) : d_(d), pos_(kHeaderSize) {}
  bool has(std::size_t n) const { return n <= d_.size() - pos_; }
  template <class T>
  bool get(T& v) {
    if (!has(sizeof(T))) return false;
    std::memcpy(&v, d_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool floats(float* p, std::size_t n) {
    if (n > (d_.size() - pos_) / sizeof(float)) return false;
    if (n) std::memcpy(p, d_.data() + pos_, n * sizeof(float));
    pos_ += n * sizeof(float);
    return true;
  }
  bool bytes(const std::uint8_t*& p, std::size_t n) {
    if (!has(n)) return false;
    p = d_.data() + pos_;
    pos_ += n;
    return true;
  }
  DecodeError name(std::string& s) {
    std::uint8_t len = 0;
    if (!get(len)) return DecodeError::truncated;
    if (len == 0 || len > kMaxLabelLength) return DecodeError::bad_label;
    const std::uint8_t* p = nullptr;
    if (!bytes(p, len)) return DecodeError::truncated;
    s.assign(reinterpret_cast<const char*>(p), len);
    if (s.find('\0') != std::string::npos) return DecodeError::bad_label;
    return DecodeError::ok;
  }
  bool at_end() const { return pos_ == d_.size(); }

 private:
  std::span<const std::uint8_t> d_;
  std::size_t pos_;
};

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

#define OMC_TRY(expr)                                  \
  do {                                                 \
    if (!(expr)) return DecodeError::truncated;        \
  } while (0)
#define OMC_TRY_ERR(expr)                              \
  do {                                                 \
    const DecodeError e_ = (expr);                     \
    if (e_ != DecodeError::ok) return e_;              \
  } while (0)

DecodeError decode_names(Reader& r, std::uint16_t n, int limit, std::vector<std::string>& names) {
  if (n == 0 || n > limit) return DecodeError::bad_count;
  names.assign(n, {});
  for (auto& s : names) OMC_TRY_ERR(r.name(s));
  return DecodeError::ok;
}

DecodeError decode_body(Reader& r, MessageType type, std::uint32_t session, Message& out) {
  switch (type) {
    case MessageType::labels: {
      Labels m;
      m.session = session;
      std::uint16_t n = 0;
      OMC_TRY(r.get(n));
      OMC_TRY_ERR(decode_names(r, n, kMaxMarkers, m.labels));
      out = std::move(m);
      return DecodeError::ok;
    }
    case MessageType::frame: {
      Frame m;
      m.session = session;
      std::uint16_t k = 0;
      std::uint8_t enc = 0, reserved = 0;
      OMC_TRY(r.get(m.frame) && r.get(m.capture_time_ns) && r.get(k) && r.get(enc) && r.get(reserved));
      if (k == 0 || k > kMaxMarkers) return DecodeError::bad_count;
      if (enc > 1) return DecodeError::bad_encoding;
      m.encoding = static_cast<PositionEncoding>(enc);
      const std::uint8_t* mask = nullptr;
      OMC_TRY(r.bytes(mask, mask_bytes(k)));
      m.visible.resize(k);
      int nvis = 0;
      for (int i = 0; i < k; ++i) nvis += m.visible[i] = (mask[i / 8] >> (i % 8)) & 1u;
      if (k % 8 != 0 && (mask[k / 8] >> (k % 8)) != 0) return DecodeError::bad_mask;
      m.positions.assign(static_cast<std::size_t>(k) * 3, 0.0f);
      if (m.encoding == PositionEncoding::all_markers) {
        OMC_TRY(r.floats(m.positions.data(), m.positions.size()));
      } else {
        float xyz[3];
        for (int i = 0; i < k; ++i) {
          if (!m.visible[i]) continue;
          OMC_TRY(r.floats(xyz, 3));
          std::memcpy(&m.positions[static_cast<std::size_t>(i) * 3], xyz, sizeof xyz);
        }
      }
      for (int i = 0; i < k; ++i)
        for (int c = 0; c < 3; ++c) {
          float& v = m.positions[static_cast<std::size_t>(i) * 3 + c];
          if (!m.visible[i]) v = 0.0f;  // whatever a sender put there is not data
          else if (!std::isfinite(v)) return DecodeError::non_finite;
        }
      (void)nvis;
      out = std::move(m);
      return DecodeError::ok;
    }
    case MessageType::result: {
      Result m;
      m.session = session;
      std::uint16_t j = 0, k = 0;
      OMC_TRY(r.get(m.frame) && r.get(m.capture_time_ns) && r.get(m.server_latency_ns) && r.get(m.solve_ns) &&
              r.get(m.flags) && r.get(m.num_visible) && r.get(j) && r.get(k));
      if (j == 0 || j > kMaxJoints || k == 0 || k > kMaxMarkers) return DecodeError::bad_count;
      m.joints.resize(static_cast<std::size_t>(j) * 3);
      m.rotations.resize(static_cast<std::size_t>(j) * 4);
      m.markers.resize(static_cast<std::size_t>(k) * 3);
      OMC_TRY(r.floats(m.joints.data(), m.joints.size()) && r.floats(m.rotations.data(), m.rotations.size()) &&
              r.floats(m.markers.data(), m.markers.size()));
      if (!all_finite(m.joints) || !all_finite(m.rotations) || !all_finite(m.markers))
        return DecodeError::non_finite;
      out = std::move(m);
      return DecodeError::ok;
    }
    case MessageType::labels_request:
      out = LabelsRequest{session};
      return DecodeError::ok;
    case MessageType::stats_request:
      out = StatsRequest{session};
      return DecodeError::ok;
    case MessageType::model_info: {
      ModelInfo m;
      m.session = session;
      std::uint16_t j = 0, k = 0;
      OMC_TRY(r.get(m.matched) && r.get(j) && r.get(k));
      OMC_TRY_ERR(decode_names(r, j, kMaxJoints, m.joint_names));
      m.parents.resize(j);
      for (auto& p : m.parents) {
        OMC_TRY(r.get(p));
        if (p < -1 || p >= static_cast<int>(j)) return DecodeError::bad_parent;
      }
      OMC_TRY_ERR(decode_names(r, k, kMaxMarkers, m.marker_names));
      if (m.matched > k) return DecodeError::bad_count;
      out = std::move(m);
      return DecodeError::ok;
    }
    case MessageType::stats: {
      Stats m;
      m.session = session;
      std::uint16_t n = 0;
      OMC_TRY(r.get(n));
      // A newer server may send more counters: read ours, refuse fewer.
      if (n < stat_count || n > 64) return DecodeError::bad_count;
      for (int i = 0; i < n; ++i) {
        std::uint64_t v = 0;
        OMC_TRY(r.get(v));
        if (i < stat_count) m.counters[i] = v;
      }
      OMC_TRY(r.get(m.latency_p50_ns) && r.get(m.latency_p99_ns) && r.get(m.latency_max_ns));
      out = m;
      return DecodeError::ok;
    }
  }
  return DecodeError::unknown_type;
}

}  // namespace

DecodeError peek_header(std::span<const std::uint8_t> d, MessageType& type, std::uint32_t& session) {
  if (d.size() < kHeaderSize) return DecodeError::too_short;
  if (d.size() > kMaxPacketSize) return DecodeError::too_large;
  if (std::memcmp(d.data(), kMagic.data(), kMagic.size()) != 0) return DecodeError::bad_magic;
  if (d[4] != kVersion) return DecodeError::bad_version;
  if (d[5] < 1 || d[5] > 7) return DecodeError::unknown_type;
  std::uint16_t len = 0;
  std::memcpy(&len, d.data() + 6, 2);
  if (len != d.size()) return DecodeError::length_mismatch;
  type = static_cast<MessageType>(d[5]);
  std::memcpy(&session, d.data() + 8, 4);
  return DecodeError::ok;
}

DecodeError decode(std::span<const std::uint8_t> d, Message& out) {
  MessageType type{};
  std::uint32_t session = 0;
  OMC_TRY_ERR(peek_header(d, type, session));
  Reader r(d);
  OMC_TRY_ERR(decode_body(r, type, session, out));
  return r.at_end() ? DecodeError::ok : DecodeError::trailing_bytes;
}

// ---- encoders -------------------------------------------------------------

void encode(const Labels& m, std::vector<std::uint8_t>& out) {
  check_count(m.labels.size(), kMaxMarkers, "label");
  Writer w(out, MessageType::labels, m.session);
  w.u16(static_cast<std::uint16_t>(m.labels.size()));
  for (const auto& s : m.labels) w.name(s, "label");
  w.finish();
}

void encode(const Frame& m, std::vector<std::uint8_t>& out) {
  const std::size_t k = m.visible.size();
  check_count(k, kMaxMarkers, "marker");
  if (m.positions.size() != k * 3)
    throw Error(fmt::format("stream: FRAME has {} position floats for {} markers", m.positions.size(), k));
  Writer w(out, MessageType::frame, m.session);
  w.u64(m.frame);
  w.u64(m.capture_time_ns);
  w.u16(static_cast<std::uint16_t>(k));
  w.u8(static_cast<std::uint8_t>(m.encoding));
  w.u8(0);
  std::uint8_t mask[kMaxMarkers / 8] = {};
  for (std::size_t i = 0; i < k; ++i) {
    if (!m.visible[i]) continue;
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(m.positions[i * 3 + c]))
        throw Error(fmt::format("stream: FRAME {} marker {} is visible but not finite", m.frame, i));
    mask[i / 8] |= static_cast<std::uint8_t>(1u << (i % 8));
  }
  for (std::size_t b = 0; b < mask_bytes(static_cast<int>(k)); ++b) w.u8(mask[b]);
  if (m.encoding == PositionEncoding::all_markers) {
    // Hidden markers go out as 0: receivers ignore them, and NaN on the wire
    // would only invite someone to use it.
    for (std::size_t i = 0; i < k; ++i) {
      const float zero[3] = {0, 0, 0};
      w.floats(m.visible[i] ? &m.positions[i * 3] : zero, 3);
    }
  } else {
    for (std::size_t i = 0; i < k; ++i)
      if (m.visible[i]) w.floats(&m.positions[i * 3], 3);
  }
  w.finish();
}

void encode(const Result& m, std::vector<std::uint8_t>& out) {
  const std::size_t j = m.joints.size() / 3, k = m.markers.size() / 3;
  check_count(j, kMaxJoints, "joint");
  check_count(k, kMaxMarkers, "marker");
  if (m.joints.size() != j * 3 || m.rotations.size() != j * 4 || m.markers.size() != k * 3)
    throw Error("stream: RESULT arrays have inconsistent sizes");
  Writer w(out, MessageType::result, m.session);
  w.u64(m.frame);
  w.u64(m.capture_time_ns);
  w.u32(m.server_latency_ns);
  w.u32(m.solve_ns);
  w.u16(m.flags);
  w.u16(m.num_visible);
  w.u16(static_cast<std::uint16_t>(j));
  w.u16(static_cast<std::uint16_t>(k));
  w.floats(m.joints.data(), m.joints.size());
  w.floats(m.rotations.data(), m.rotations.size());
  w.floats(m.markers.data(), m.markers.size());
  w.finish();
}

void encode(const LabelsRequest& m, std::vector<std::uint8_t>& out) {
  Writer w(out, MessageType::labels_request, m.session);
  w.finish();
}

void encode(const StatsRequest& m, std::vector<std::uint8_t>& out) {
  Writer w(out, MessageType::stats_request, m.session);
  w.finish();
}

void encode(const ModelInfo& m, std::vector<std::uint8_t>& out) {
  check_count(m.joint_names.size(), kMaxJoints, "joint");
  check_count(m.marker_names.size(), kMaxMarkers, "marker");
  if (m.parents.size() != m.joint_names.size()) throw Error("stream: MODEL_INFO needs one parent per joint");
  if (m.matched > m.marker_names.size()) throw Error("stream: MODEL_INFO matched exceeds the marker count");
  Writer w(out, MessageType::model_info, m.session);
  w.u16(m.matched);
  w.u16(static_cast<std::uint16_t>(m.joint_names.size()));
  w.u16(static_cast<std::uint16_t>(m.marker_names.size()));
  for (const auto& s : m.joint_names) w.name(s, "joint name");
  for (auto p : m.parents) {
    if (p < -1 || p >= static_cast<int>(m.joint_names.size())) throw Error("stream: MODEL_INFO parent out of range");
    w.put(p);
  }
  for (const auto& s : m.marker_names) w.name(s, "marker name");
  w.finish();
}

void encode(const Stats& m, std::vector<std::uint8_t>& out) {
  Writer w(out, MessageType::stats, m.session);
  w.u16(stat_count);
  for (auto v : m.counters) w.u64(v);
  w.u32(m.latency_p50_ns);
  w.u32(m.latency_p99_ns);
  w.u32(m.latency_max_ns);
  w.finish();
}

void encode(const Message& m, std::vector<std::uint8_t>& out) {
  std::visit([&](const auto& v) { encode(v, out); }, m);
}

std::size_t frame_packet_size(int markers, int visible, PositionEncoding encoding) {
  const int n = encoding == PositionEncoding::all_markers ? markers : visible;
  return kHeaderSize + 20 + mask_bytes(markers) + static_cast<std::size_t>(n) * 12;
}

std::size_t result_packet_size(int joints, int markers) {
  return kHeaderSize + 32 + static_cast<std::size_t>(joints) * 28 + static_cast<std::size_t>(markers) * 12;
}

}  // namespace omc::stream
