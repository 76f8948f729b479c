#pragma once
// The client and load generator behind `openmocap stream-client`: sends
// LABELS then FRAMEs at a fixed rate (a take looped, or synthetic frames from
// the model's rest markers), receives RESULTs on a second thread and
// reports sustained rate, end-to-end latency (capture timestamp -> RESULT
// received) and every lost, late or unexpected result.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/solver/model_config.hpp"
#include "openmocap/stream/protocol.hpp"
#include "openmocap/stream/server.hpp"

namespace omc::stream {

/// Frames to send: K labels, then per frame K xyz (float) and K flags.
struct FrameSource {
  std::vector<std::string> labels;
  double fps = 120.0;
  int frames = 0;
  std::vector<float> positions;       ///< frames * K * 3 (0 where hidden)
  std::vector<std::uint8_t> visible;  ///< frames * K
  int markers() const { return static_cast<int>(labels.size()); }

  /// A take (npz or C3D, read_take) in the model's marker order; markers the
  /// take lacks are hidden in every frame. Labels are the model's names.
  static FrameSource from_take(const std::filesystem::path& path, const SolverConfig& config);
  /// `frames` frames of the model's rest markers standing 1 m up, swaying
  /// and turning slowly, each marker hidden with probability `occlusion`.
  static FrameSource synthetic(const SolverConfig& config, int frames, double fps, double occlusion,
                               std::uint64_t seed);
};

struct ClientOptions {
  std::string target = "127.0.0.1:9763";
  std::string bind = "0.0.0.0:0";  ///< local address (port 0 = any)
  double rate_hz = 240.0;
  double duration_s = 10.0;
  std::int64_t max_frames = 0;  ///< frames to send (0 = rate * duration)
  PositionEncoding encoding = PositionEncoding::visible_only;
  /// Prepended to every label ("Subject:"), to exercise the server's mapping.
  std::string label_prefix;
  std::uint32_t session = 0;  ///< 0 = random
  double labels_interval_s = 1.0;  ///< LABELS repeated this often (late servers)
  double loss = 0.0;     ///< probability a frame is not sent (simulated loss)
  double reorder = 0.0;  ///< probability a frame is sent after its successor
  double drain_s = 0.5;  ///< wait for outstanding RESULTs after the last FRAME
  std::uint64_t seed = 1;
  std::ostream* log = nullptr;
  /// Called on the receive thread for every RESULT (tests).
  std::function<void(const Result&)> on_result;
  /// Keep a ClientFrameTrace per RESULT (ClientReport::trace).
  bool trace = false;
};

/// Stage times of one answered frame, ns on the steady clock (as
/// FrameTrace on the server: the two join on frame).
struct ClientFrameTrace {
  std::uint64_t frame = 0;
  std::int64_t scheduled_ns = 0;  ///< the capture timestamp sent
  std::int64_t sent_ns = 0;       ///< just before sendto() (0: unknown)
  std::int64_t arrived_ns = 0;    ///< kernel queued the RESULT (SO_TIMESTAMPNS)
  std::int64_t read_ns = 0;       ///< the receive thread read it
  std::uint32_t server_latency_ns = 0;
};

struct ClientReport {
  std::int64_t frames = 0;          ///< frames scheduled
  std::int64_t sent = 0;            ///< FRAME datagrams sent (incl. reordered)
  std::int64_t not_sent_loss = 0;   ///< withheld by --loss
  std::int64_t reordered = 0;       ///< sent after their successor
  std::int64_t results = 0;         ///< RESULTs received for frames sent (first copy)
  std::int64_t valid_results = 0;   ///< of which solved (valid flag)
  std::int64_t lost = 0;            ///< frames sent that got no RESULT
  std::int64_t late_results = 0;    ///< RESULTs that came after one for a newer frame
  std::int64_t out_of_order_flags = 0;  ///< RESULTs the server flagged out of order
  std::int64_t duplicate_results = 0;
  std::int64_t unexpected = 0;      ///< RESULTs for frames never sent / other sessions
  std::int64_t labels_sent = 0, labels_requests = 0;
  std::int64_t send_errors = 0;
  int model_matched = -1;           ///< from MODEL_INFO (-1: none came)
  double send_rate_hz = 0;          ///< achieved FRAME rate
  double results_per_s = 0;         ///< RESULTs / (first send -> last RESULT)
  LatencySummary e2e;               ///< capture timestamp -> RESULT received
  LatencySummary send_to_result;    ///< actual FRAME send -> RESULT received (no pacing lag)
  LatencySummary server;            ///< the server's receive -> sent, from RESULTs
  LatencySummary send_lag;          ///< pacing: actual send - scheduled time
  LatencySummary receive_wait;      ///< RESULT kernel arrival -> read by the receive thread
  std::vector<ClientFrameTrace> trace;  ///< ClientOptions::trace, in arrival order
  std::optional<Stats> server_stats;
  Json to_json() const;
  std::string to_text() const;
  /// CSV of `trace`: a header line, then one line per RESULT.
  void write_trace(std::ostream& out) const;
};

ClientReport run_client(const FrameSource& source, const ClientOptions& options);

}  // namespace omc::stream
