#pragma once
// A minimal RFC 6455 WebSocket broadcaster for `openmocap serve --ws`: it
// pushes JSON text messages to every connected browser (the live viewer).
//
// Everything is non-blocking and driven by poll() from the solve loop, so a
// slow or dead browser never stalls solving: a client whose socket buffer is
// full loses the message (counted in WsStats::dropped) instead of queueing;
// a client that errs or violates the protocol is closed (counted).
// Client frames are read only to answer ping (pong) and close; text and
// binary messages from the browser are ignored.
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "openmocap/stream/udp.hpp"

namespace omc::stream {

/// Sec-WebSocket-Accept for a Sec-WebSocket-Key: base64(SHA-1(key + GUID)).
std::string websocket_accept(std::string_view key);
/// One unmasked, unfragmented server frame (opcode 0x1 text by default).
std::vector<std::uint8_t> websocket_frame(std::string_view payload, std::uint8_t opcode = 0x1);

struct WsOptions {
  /// More open connections than this are refused (HTTP 503) at accept.
  int max_clients = 16;
  /// A handshake request longer than this is rejected (HTTP 400).
  std::size_t max_request_bytes = 8192;
  /// A client frame (after unmasking) longer than this closes the client.
  std::size_t max_client_frame = 1 << 16;
  /// Bytes a client may have waiting in our user-space queue (the tail of a
  /// partly sent message and control replies); a message that does not fit
  /// is dropped for that client.
  std::size_t max_queued_bytes = 1 << 20;
  /// A connection that has not completed its handshake after this long is
  /// closed (counted as rejected), so idle sockets cannot hold every slot.
  double handshake_timeout_s = 5.0;
};

struct WsStats {
  std::uint64_t accepted = 0;    ///< TCP connections accepted
  std::uint64_t handshakes = 0;  ///< successful upgrades
  std::uint64_t rejected = 0;    ///< bad handshakes or over max_clients
  std::uint64_t closed = 0;      ///< upgraded clients closed (by them, error, protocol)
  std::uint64_t messages = 0;    ///< broadcast() calls
  std::uint64_t sent = 0;        ///< messages queued to a client (sum over clients)
  std::uint64_t dropped = 0;     ///< messages skipped for a client whose buffer was full
  std::uint64_t pings = 0;       ///< pings answered
};

class WebSocketServer {
 public:
  /// Listens on `local` (TCP; port 0 = any free port). Throws omc::Error.
  explicit WebSocketServer(const Endpoint& local, WsOptions options = {});
  ~WebSocketServer();
  WebSocketServer(const WebSocketServer&) = delete;
  WebSocketServer& operator=(const WebSocketServer&) = delete;

  Endpoint local() const;
  /// Accepts, advances handshakes, reads client frames, flushes queues.
  /// Never blocks; call it often (each loop iteration of the solver).
  void poll();
  /// Sent to every client right after its handshake and, when changed, at
  /// once to every connected client.
  void set_hello(std::string text);
  /// Queues one text message to every upgraded client; returns how many
  /// got it (the others dropped it, counted).
  int broadcast(std::string_view text);
  /// Upgraded clients open now.
  int clients() const;
  const WsStats& stats() const { return stats_; }

 private:
  struct Client {
    int fd = -1;
    bool upgraded = false;
    std::string in;                 ///< request bytes, then client frame bytes
    std::vector<std::uint8_t> out;  ///< not yet written to the socket
    bool closing = false;           ///< close after `out` is flushed
    std::chrono::steady_clock::time_point accepted{};
  };
  void accept_all();
  bool read_client(Client& c);  ///< false = close it
  bool handshake(Client& c);    ///< false = close it
  bool client_frames(Client& c);
  bool flush(Client& c);        ///< false = error (close)
  void queue(Client& c, const std::vector<std::uint8_t>& bytes);
  void close_client(Client& c);

  WsOptions options_;
  int fd_ = -1;
  std::vector<Client> clients_;
  std::string hello_;
  WsStats stats_;
};

}  // namespace omc::stream
