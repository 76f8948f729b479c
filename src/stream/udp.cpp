#include "openmocap/stream/udp.hpp"

#include <arpa/inet.h>
#include <fmt/format.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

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

long UdpSocket::receive(std::span<std::uint8_t> data, Endpoint& from, int timeout_ms) {
  for (;;) {
    pollfd p{fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, timeout_ms);
    if (rc == 0) return -1;
    if (rc < 0) {
      if (errno == EINTR) return -1;
      throw Error(fmt::format("udp: poll(): {}", std::strerror(errno)));
    }
    socklen_t len = sizeof from.addr;
    const ssize_t n = ::recvfrom(fd_, data.data(), data.size(), MSG_DONTWAIT,
                                 reinterpret_cast<sockaddr*>(&from.addr), &len);
    if (n >= 0) return static_cast<long>(n);
    // ECONNREFUSED: an ICMP error for an earlier send (the peer went away).
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == ECONNREFUSED) {
      if (timeout_ms == 0) return -1;
      continue;
    }
    if (errno == EINTR) return -1;
    throw Error(fmt::format("udp: recvfrom(): {}", std::strerror(errno)));
  }
}

}  // namespace omc::stream
