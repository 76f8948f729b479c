#pragma once
// The live solver behind `openmocap serve`: receives FRAME datagrams,
// maps each session's LABELS onto the model's markers once, solves every
// frame it accepts and sends a RESULT back. Every datagram is counted in
// exactly one bucket (protocol.hpp StatIndex): nothing is dropped silently.
//
// The classification (ingest) and the solving (solve_pending) are separate
// from the socket loop (run) so that tests can drive them deterministically.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "openmocap/core/json.hpp"
#include "openmocap/solver/solver_model.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/stream/protocol.hpp"
#include "openmocap/stream/udp.hpp"
#include "openmocap/stream/websocket.hpp"

namespace omc::stream {

enum class SolveMode {
  single,  ///< solve each FRAME as soon as it is received
  batch,   ///< drain the socket, then solve the waiting frames as one batch
};

struct ServerOptions {
  std::string bind = "127.0.0.1:9763";
  /// Where RESULT/MODEL_INFO/STATS go; empty = back to each session's sender.
  std::string reply_to;
  SolveMode mode = SolveMode::single;
  /// Batch mode: at most this many frames per solve; threads > 1 splits a
  /// batch across threads (single mode always solves on the receive thread).
  int max_batch = 16;
  int threads = 1;
  /// Stop after this many solved frames / seconds (0 = no limit).
  std::int64_t max_frames = 0;
  double duration_s = 0.0;
  /// Stop once no datagram came for this long after the first one (0 = never);
  /// lets a test server end by itself when its client is done.
  double idle_exit_s = 0.0;
  /// Periodic stats line on `log` (0 or no log = none).
  double stats_interval_s = 1.0;
  std::ostream* log = nullptr;
  /// Set (e.g. by a signal handler) to stop run() within ~50 ms.
  const std::atomic<bool>* stop = nullptr;
  SolveOptions solve;
  /// Also broadcast results as JSON over WebSocket on this host:port (empty
  /// = off; docs/FORMATS.md "WebSocket messages"), for the live viewer.
  std::string ws_bind;
  /// At most this many "result" messages per second (0 = every frame); the
  /// frames in between are counted as ws_throttled, not sent.
  double ws_max_rate = 60.0;
  /// Keep a FrameTrace per solved frame (write_trace), for the latency
  /// breakdown of a benchmark; off: nothing per frame beyond two u32s.
  bool trace = false;
};

/// Stage times of one solved frame, ns on the steady clock (CLOCK_MONOTONIC,
/// shared by every process of the host, so a client's trace joins on
/// session + frame).
struct FrameTrace {
  std::uint32_t session = 0;
  std::uint64_t frame = 0;
  std::uint64_t capture_ns = 0;      ///< the client's capture timestamp (its clock)
  std::int64_t arrived_ns = 0;       ///< kernel queued the datagram (SO_TIMESTAMPNS)
  std::int64_t received_ns = 0;      ///< the server read it
  std::int64_t solve_start_ns = 0, solve_end_ns = 0;
  std::int64_t sent_ns = 0;          ///< RESULT sendto() returned
};

/// WebSocket side counters (ServerSummary::to_json "websocket").
struct WsCounters {
  WsStats ws;
  std::uint64_t results = 0;    ///< result messages broadcast
  std::uint64_t throttled = 0;  ///< solved frames not broadcast (rate limit)
  std::uint64_t unwatched = 0;  ///< solved frames not broadcast: no client connected
};

/// Latency percentiles of a sample set (ns), nearest-rank.
struct LatencySummary {
  std::int64_t count = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0, mean_ms = 0;
  static LatencySummary of(std::vector<std::uint32_t> ns);
  Json to_json() const;
};

struct ServerSummary {
  std::array<std::uint64_t, stat_count> counters{};
  std::array<std::uint64_t, kDecodeErrorCount> malformed_by_kind{};
  LatencySummary latency;        ///< receive -> RESULT sent
  LatencySummary queue;          ///< kernel arrival -> receive (the wait to be read)
  LatencySummary solve;          ///< solver time per frame
  double seconds = 0;            ///< first to last solved frame
  double frames_per_s = 0;       ///< solved frames / seconds
  double mean_batch = 0;         ///< frames per solve call
  bool has_ws = false;
  WsCounters ws;
  Json to_json() const;
  /// Multi-line human summary.
  std::string to_text() const;
};

class StreamServer {
 public:
  using Clock = std::chrono::steady_clock;

  /// Binds the socket now (so local() gives the port for "127.0.0.1:0").
  StreamServer(const SolverModel& model, ServerOptions options);

  Endpoint local() const { return socket_.local(); }
  /// The WebSocket address (ServerOptions::ws_bind); throws if off.
  Endpoint ws_local() const;
  /// Receives, solves and answers until a stop condition (options).
  void run();

  /// Classifies one datagram and queues an accepted FRAME; replies that are
  /// not RESULTs (MODEL_INFO, LABELS_REQUEST, STATS) are sent at once.
  /// `arrived`: when the kernel queued it (default: `received`).
  void ingest(std::span<const std::uint8_t> datagram, const Endpoint& from, Clock::time_point received,
              Clock::time_point arrived = {});
  /// Solves the queued frames (in frame order per session) and sends their
  /// RESULTs. Returns how many were solved.
  int solve_pending();
  std::size_t pending() const { return pending_.size(); }

  const std::array<std::uint64_t, stat_count>& counters() const { return counters_; }
  ServerSummary summary() const;
  /// One line of the current counters (the periodic stderr line).
  std::string stats_line() const;
  /// The per-frame stage times (ServerOptions::trace), in solve order.
  const std::vector<FrameTrace>& traces() const { return traces_; }
  /// CSV: a header line, then one line per FrameTrace (docs/FORMATS.md).
  static void write_trace(std::ostream& out, const std::vector<FrameTrace>& traces);

 private:
  struct Session {
    bool has_labels = false;
    std::vector<std::string> labels;
    std::vector<int> input_of_model;  ///< K model markers -> input index or -1
    int matched = 0;
    Endpoint peer;
    bool any_received = false, any_solved = false;
    std::uint64_t highest_received = 0, newest_solved = 0;
    /// Which of the last kSeenWindow frame numbers (up to highest_received)
    /// were received, to tell duplicates from late frames.
    std::vector<std::uint64_t> seen_bits;
    Clock::time_point last_labels_request{};
    Clock::time_point last_active{};
  };
  static constexpr std::uint64_t kSeenWindow = 4096;
  /// More sessions than this evict the least recently active one, so that
  /// datagrams with made-up session ids cannot grow the table without bound.
  static constexpr std::size_t kMaxSessions = 64;
  struct Pending {
    std::uint32_t session;
    std::uint64_t frame, capture_time_ns;
    Clock::time_point received, arrived;
    bool out_of_order;
    Endpoint reply;    ///< where its RESULT goes
    std::size_t slot;  ///< index into pending_markers_ / pending_visible_ (K each)
  };

  Session& session(std::uint32_t id);
  bool seen(Session& s, std::uint64_t frame);  ///< marks it; true if it was already
  void on_labels(const Labels& m, const Endpoint& from);
  void on_frame(const Frame& m, const Endpoint& from, Clock::time_point received, Clock::time_point arrived);
  void send(const std::vector<std::uint8_t>& packet, const Endpoint& to);
  const Endpoint& reply_endpoint(const Session& s) const;
  void send_result(const Pending& p, const SolverModel::Output& out, std::uint32_t solve_ns,
                   Clock::time_point solve_start, Clock::time_point solve_end);

  void broadcast_ws(const Pending& p, const SolverModel::Output& out);

  const SolverModel& model_;
  ServerOptions options_;
  std::unique_ptr<WebSocketServer> ws_;
  WsCounters ws_counters_;
  Clock::time_point ws_last_{};
  bool ws_any_ = false;
  UdpSocket socket_;
  bool has_reply_to_ = false;
  Endpoint reply_to_;
  std::map<std::uint32_t, Session> sessions_;
  std::array<std::uint64_t, stat_count> counters_{};
  std::array<std::uint64_t, kDecodeErrorCount> malformed_{};
  std::vector<Pending> pending_;
  std::vector<Vec3f> pending_markers_;
  std::vector<std::uint8_t> pending_visible_;
  std::vector<SolverModel::Workspace> workspaces_;
  std::vector<SolverModel::Output> outputs_;
  std::vector<Vec3f> batch_markers_;
  std::vector<std::uint8_t> batch_visible_;
  std::vector<std::uint8_t> packet_;
  Result result_;
  std::vector<std::uint32_t> latency_ns_, solve_ns_, queue_ns_;
  std::vector<FrameTrace> traces_;
  std::uint64_t solve_calls_ = 0;
  bool any_solved_ = false;
  Clock::time_point first_solved_{}, last_solved_{};
};

}  // namespace omc::stream
