#include "openmocap/stream/udp.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "openmocap/core/error.hpp"

namespace omc::stream {

Endpoint Endpoint::parse(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 == text.size())
    throw Error(fmt::format("address '{}': expected host:port", text));
  const std::string host = colon == 0 ? "0.0.0.0" : text.substr(0, colon);
  const std::string port_text = text.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_text.c_str(), &end, 10);
  if (*end != '\0' || port < 0 || port > 65535)
    throw Error(fmt::format("address '{}': port '{}' is not 0..65535", text, port_text));
  Endpoint e;
  e.addr.sin_family = AF_INET;
  e.addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &e.addr.sin_addr) != 1) {
    addrinfo hints{}, *res = nullptr;
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res);
    if (rc != 0 || res == nullptr)
      throw Error(fmt::format("address '{}': cannot resolve host '{}' ({})", text, host, gai_strerror(rc)));
    e.addr.sin_addr = reinterpret_cast<const sockaddr_in*>(res->ai_addr)->sin_addr;
    freeaddrinfo(res);
  }
  return e;
}

std::string Endpoint::to_string() const {
  char buf[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &addr.sin_addr, buf, sizeof buf);
  return fmt::format("{}:{}", buf, port());
}

std::uint16_t Endpoint::port() const { return ntohs(addr.sin_port); }

bool Endpoint::operator==(const Endpoint& o) const {
  return addr.sin_addr.s_addr == o.addr.sin_addr.s_addr && addr.sin_port == o.addr.sin_port;
}

UdpSocket::UdpSocket(const Endpoint& local, int receive_buffer_bytes) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw Error(fmt::format("udp: socket(): {}", std::strerror(errno)));
  if (receive_buffer_bytes > 0)
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes);
  // Kernel arrival times for the latency breakdown; a kernel without them
  // leaves receive() reporting the return time instead.
  const int on = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local.addr), sizeof local.addr) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw Error(fmt::format("udp: cannot bind {}: {}", local.to_string(), std::strerror(err)));
  }
}

UdpSocket::~UdpSocket() {
  if (fd_ >= 0) ::close(fd_);
}

Endpoint UdpSocket::local() const {
  Endpoint e;
  socklen_t len = sizeof e.addr;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&e.addr), &len);
  return e;
}

bool UdpSocket::send_to(std::span<const std::uint8_t> data, const Endpoint& to) {
  const ssize_t n = ::sendto(fd_, data.data(), data.size(), 0, reinterpret_cast<const sockaddr*>(&to.addr),
                             sizeof to.addr);
  return n == static_cast<ssize_t>(data.size());
}

namespace {
// SO_TIMESTAMPNS is CLOCK_REALTIME; the latencies are on the steady clock
// (CLOCK_MONOTONIC), which other processes on the host share.
std::chrono::steady_clock::time_point realtime_to_steady(const timespec& ts) {
  timespec real{};
  ::clock_gettime(CLOCK_REALTIME, &real);
  const auto mono_now = std::chrono::steady_clock::now();
  const std::int64_t age_ns = (static_cast<std::int64_t>(real.tv_sec) - ts.tv_sec) * 1000000000ll +
                              (static_cast<std::int64_t>(real.tv_nsec) - ts.tv_nsec);
  return mono_now - std::chrono::nanoseconds(std::max<std::int64_t>(0, age_ns));
}
}  // namespace

long UdpSocket::receive(std::span<std::uint8_t> data, Endpoint& from, int timeout_ms,
                        std::chrono::steady_clock::time_point* arrived) {
  for (;;) {
    pollfd p{fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, timeout_ms);
    if (rc == 0) return -1;
    if (rc < 0) {
      if (errno == EINTR) return -1;
      throw Error(fmt::format("udp: poll(): {}", std::strerror(errno)));
    }
    iovec iov{data.data(), data.size()};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_name = &from.addr;
    msg.msg_namelen = sizeof from.addr;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n >= 0) {
      if (arrived) {
        *arrived = std::chrono::steady_clock::now();
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
          if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts{};
            std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
            *arrived = std::min(*arrived, realtime_to_steady(ts));
          }
        }
      }
      // recvfrom() semantics: a datagram larger than the buffer is cut to it.
      return static_cast<long>(std::min<std::size_t>(static_cast<std::size_t>(n), data.size()));
    }
    // ECONNREFUSED: an ICMP error for an earlier send (the peer went away).
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ECONNREFUSED) {
      if (timeout_ms == 0) return -1;
      continue;
    }
    if (errno == EINTR) return -1;
    throw Error(fmt::format("udp: recvmsg(): {}", std::strerror(errno)));
  }
}

}  // namespace omc::stream
