#pragma once
// The live-stream wire protocol (docs/FORMATS.md "## Live stream protocol"):
// little-endian datagrams, each one message, with a 12-byte header (magic
// "OMCS", version, type, total length, session id). The decoder is the
// untrusted-input boundary of `serve` (and is fuzzed): it checks every length
// and count before reading and reports what was wrong as a DecodeError, never
// by throwing or reading past the datagram.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace omc::stream {

inline constexpr std::array<std::uint8_t, 4> kMagic = {'O', 'M', 'C', 'S'};
inline constexpr std::uint8_t kVersion = 1;
inline constexpr std::size_t kHeaderSize = 12;
/// Largest datagram either side sends or accepts. A FRAME of 53 markers is at
/// most 675 bytes and a RESULT of 31 joints + 41 markers 1,404 bytes, so both
/// fit one Ethernet datagram (1,472 bytes of UDP payload); a RESULT of 53
/// markers (1,548) is IP-fragmented on a LAN, which loopback does not mind.
inline constexpr std::size_t kMaxPacketSize = 8192;
inline constexpr int kMaxMarkers = 256;
inline constexpr int kMaxJoints = 256;
inline constexpr std::size_t kMaxLabelLength = 64;

enum class MessageType : std::uint8_t {
  labels = 1,          ///< client -> server: the marker labels of a session
  frame = 2,           ///< client -> server: one frame of marker positions
  result = 3,          ///< server -> client: the solve of one frame
  labels_request = 4,  ///< server -> client: "send LABELS", frames came without
  model_info = 5,      ///< server -> client: joint and marker names of RESULTs
  stats_request = 6,   ///< client -> server: "send STATS now"
  stats = 7,           ///< server -> client: counters
};
std::string_view to_string(MessageType type);

/// LABELS: the input's marker labels in the order FRAME positions use.
struct Labels {
  std::uint32_t session = 0;
  std::vector<std::string> labels;  ///< 1..kMaxMarkers, each 1..64 bytes, no NUL
};

/// How FRAME carries positions.
enum class PositionEncoding : std::uint8_t {
  visible_only = 0,  ///< one xyz per set mask bit, in marker order
  all_markers = 1,   ///< xyz for every marker; hidden ones are ignored
};

/// FRAME: marker positions (float32 metres, world, Z up) and visibility.
struct Frame {
  std::uint32_t session = 0;
  std::uint64_t frame = 0;            ///< capture frame number
  std::uint64_t capture_time_ns = 0;  ///< sender's clock; echoed in RESULT
  PositionEncoding encoding = PositionEncoding::visible_only;
  std::vector<std::uint8_t> visible;  ///< K (0/1); K must match the session's LABELS
  /// K xyz triples (decode fills every marker; a hidden marker's entry is 0
  /// after decoding visible_only and must not be used: visible says so).
  std::vector<float> positions;
};

/// RESULT flags.
enum ResultFlags : std::uint16_t {
  result_valid = 1,           ///< solved (else too few usable markers: data zero)
  result_out_of_order = 2,    ///< solved although a newer frame had been received
};

/// RESULT: one solved frame, joints/markers in the model's order (MODEL_INFO).
struct Result {
  std::uint32_t session = 0;
  std::uint64_t frame = 0;
  std::uint64_t capture_time_ns = 0;  ///< the FRAME's, echoed
  std::uint32_t server_latency_ns = 0;  ///< datagram received -> this RESULT encoded
  std::uint32_t solve_ns = 0;         ///< solver time of the frame (its share of a batch)
  std::uint16_t flags = 0;
  std::uint16_t num_visible = 0;      ///< usable input markers after label mapping
  std::vector<float> joints;          ///< J xyz, world metres
  std::vector<float> rotations;       ///< J quaternions w,x,y,z (joint frame -> world)
  std::vector<float> markers;         ///< K xyz: filled and corrected
};

/// LABELS_REQUEST and STATS_REQUEST carry only the header.
struct LabelsRequest {
  std::uint32_t session = 0;
};
struct StatsRequest {
  std::uint32_t session = 0;
};

/// MODEL_INFO: sent in reply to every LABELS.
struct ModelInfo {
  std::uint32_t session = 0;
  std::uint16_t matched = 0;  ///< model markers found among the session's labels
  std::vector<std::string> joint_names;
  std::vector<std::int16_t> parents;  ///< J, -1 for the root
  std::vector<std::string> marker_names;
};

/// Server counters (`serve` prints the same ones). Every received datagram
/// lands in exactly one of: solved, late, duplicate, malformed, no_labels,
/// layout_mismatch, ignored (a valid message the server does not act on),
/// or control (LABELS, STATS_REQUEST).
enum StatIndex : int {
  stat_received = 0,     ///< datagrams
  stat_solved,           ///< FRAMEs solved and answered (incl. invalid solves)
  stat_results_sent,     ///< RESULT datagrams sent
  stat_invalid,          ///< solved frames with too few usable markers (flag clear)
  stat_out_of_order,     ///< solved frames that arrived after a newer one
  stat_late,             ///< FRAMEs older than the session's newest solved: not solved
  stat_duplicate,        ///< FRAMEs whose number had already been received
  stat_skipped,          ///< frame numbers jumped over between solved frames
  stat_malformed,        ///< datagrams the decoder rejected
  stat_no_labels,        ///< FRAMEs of a session without LABELS (LABELS_REQUEST sent)
  stat_layout_mismatch,  ///< FRAMEs whose marker count differs from the LABELS
  stat_ignored,          ///< valid messages of a type the server does not take
  stat_control,          ///< LABELS / STATS_REQUEST
  stat_send_errors,      ///< sendto failures
  stat_count,
};
std::string_view stat_name(int index);

struct Stats {
  std::uint32_t session = 0;
  std::array<std::uint64_t, stat_count> counters{};
  /// Server latency (receive -> RESULT sent) percentiles so far, ns.
  std::uint32_t latency_p50_ns = 0, latency_p99_ns = 0, latency_max_ns = 0;
};

using Message = std::variant<Labels, Frame, Result, LabelsRequest, ModelInfo, StatsRequest, Stats>;

enum class DecodeError : std::uint8_t {
  ok = 0,
  too_short,         ///< shorter than the header
  too_large,         ///< longer than kMaxPacketSize
  bad_magic,
  bad_version,
  unknown_type,
  length_mismatch,   ///< header length != datagram length
  truncated,         ///< the body ends before its fields do
  trailing_bytes,    ///< bytes left after the last field
  bad_count,         ///< marker / joint / label count 0 or over the limit
  bad_label,         ///< empty, too long, or contains NUL
  bad_mask,          ///< mask bits set beyond the marker count
  bad_encoding,      ///< unknown PositionEncoding
  non_finite,        ///< NaN/inf where a number is required
  bad_parent,        ///< MODEL_INFO parent out of range
};
inline constexpr int kDecodeErrorCount = 15;
std::string_view to_string(DecodeError error);

/// Decodes one datagram. On error `out` is unspecified.
DecodeError decode(std::span<const std::uint8_t> datagram, Message& out);
/// Header only (type and session), for routing and counting.
DecodeError peek_header(std::span<const std::uint8_t> datagram, MessageType& type, std::uint32_t& session);

/// Encoders append nothing: `out` is replaced by the datagram. They throw
/// omc::Error when the message breaks a limit (too many markers, a label too
/// long, a non-finite visible position, a datagram over kMaxPacketSize).
void encode(const Labels& m, std::vector<std::uint8_t>& out);
void encode(const Frame& m, std::vector<std::uint8_t>& out);
void encode(const Result& m, std::vector<std::uint8_t>& out);
void encode(const LabelsRequest& m, std::vector<std::uint8_t>& out);
void encode(const ModelInfo& m, std::vector<std::uint8_t>& out);
void encode(const StatsRequest& m, std::vector<std::uint8_t>& out);
void encode(const Stats& m, std::vector<std::uint8_t>& out);
void encode(const Message& m, std::vector<std::uint8_t>& out);

/// Datagram sizes for a layout (docs, tests).
std::size_t frame_packet_size(int markers, int visible, PositionEncoding encoding);
std::size_t result_packet_size(int joints, int markers);

}  // namespace omc::stream
