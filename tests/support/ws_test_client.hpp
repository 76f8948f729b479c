#pragma once
// Test helpers for `openmocap serve --ws`: run it in the background and read
// the UDP and WebSocket ports it reports, and a blocking raw WebSocket client
// (plain POSIX sockets, RFC 6455 by hand) that reads its messages.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>

namespace omc::test {

/// `openmocap serve ARGS` in a background thread, stdout to /dev/null and
/// stderr to DIR/serve.err. The constructor waits (up to 10 s) until serve
/// has printed both "listening on 127.0.0.1:P" and "websocket on
/// ws://127.0.0.1:P/"; started() is false when it did not. ARGS should bind
/// both to 127.0.0.1:0 and end serve by itself (--idle-exit, --duration).
class ServeWsProcess {
 public:
  ServeWsProcess(const std::filesystem::path& dir, const std::string& args);
  ~ServeWsProcess();  // waits for serve to end
  ServeWsProcess(const ServeWsProcess&) = delete;
  ServeWsProcess& operator=(const ServeWsProcess&) = delete;

  bool started() const { return ws_port > 0 && udp_port > 0; }
  /// Waits for serve to end.
  void join();
  /// What serve wrote to stderr so far.
  std::string log() const;

  int udp_port = 0, ws_port = 0;

 private:
  std::filesystem::path err_;
  std::thread thread_;
};

/// A blocking WebSocket client on 127.0.0.1:port with a deadline per read.
class WsClient {
 public:
  explicit WsClient(int port);
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  bool connected() const { return connected_; }
  /// Sends the opening handshake; returns the response head (up to the blank
  /// line), or whatever came before the timeout.
  std::string handshake(double seconds = 5);
  /// One server text message (unmasked, unfragmented, FIN + text expected);
  /// nullopt on timeout or a closed connection.
  std::optional<std::string> message(double seconds);

 private:
  bool fill(std::size_t want, double seconds);
  int fd_ = -1;
  bool connected_ = false;
  std::string in_;
};

}  // namespace omc::test
