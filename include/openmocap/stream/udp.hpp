#pragma once
// A thin RAII wrapper over a POSIX IPv4 UDP socket: what serve and the
// client need (bind, send to an address, receive with a timeout), no more.
#include <netinet/in.h>

#include <chrono>
#include <cstdint>
#include <span>
#include <string>

namespace omc::stream {

/// An IPv4 address and port.
struct Endpoint {
  sockaddr_in addr{};
  /// "host:port" (host a dotted quad or a name such as localhost; port 0 =
  /// any free port when binding). Throws omc::Error naming the text.
  static Endpoint parse(const std::string& text);
  std::string to_string() const;
  std::uint16_t port() const;
  bool operator==(const Endpoint& o) const;
};

class UdpSocket {
 public:
  /// Binds to `local` (SO_REUSEADDR off: a second server on the port fails
  /// loudly). Throws omc::Error on failure. A larger receive buffer absorbs
  /// bursts while a frame is being solved.
  explicit UdpSocket(const Endpoint& local, int receive_buffer_bytes = 1 << 20);
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  /// The bound address (with the port the kernel chose for port 0).
  Endpoint local() const;
  /// False when the kernel refused the datagram (e.g. ICMP unreachable
  /// reported on an earlier send, buffer full).
  bool send_to(std::span<const std::uint8_t> data, const Endpoint& to);
  /// Waits at most timeout_ms (0 = poll, <0 = forever) for one datagram.
  /// Returns its size (0 for an empty datagram), -1 on timeout or
  /// interruption (EINTR); `data` must
  /// hold kMaxPacketSize + 1 bytes so that an oversized datagram is seen as
  /// such (its size is then the truncated buffer size).
  /// `arrived` (optional) gets the time the kernel queued the datagram
  /// (SO_TIMESTAMPNS, moved onto the steady clock), so that the wait between
  /// arrival and this call can be told from the caller's own work; it is the
  /// time of the return when the kernel gave no timestamp.
  long receive(std::span<std::uint8_t> data, Endpoint& from, int timeout_ms,
               std::chrono::steady_clock::time_point* arrived = nullptr);
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace omc::stream
