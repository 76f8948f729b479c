#include "ws_test_client.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <regex>

#include "openmocap/core/file.hpp"
#include "test_data.hpp"

namespace omc::test {

namespace fs = std::filesystem;

ServeWsProcess::ServeWsProcess(const fs::path& dir, const std::string& args) : err_(dir / "serve.err") {
  const fs::path script = dir / "serve.sh";
  write_file_atomic(script, "'" + cli_path().string() + "' serve " + args + " > /dev/null 2> '" + err_.string() +
                                "'\n");
  thread_ = std::thread([script] { (void)run_command("bash '" + script.string() + "'"); });
  for (int i = 0; i < 200 && !started(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(err_)) continue;
    const std::string text = read_file(err_);
    std::smatch m1, m2;
    if (std::regex_search(text, m1, std::regex("listening on 127\\.0\\.0\\.1:([0-9]+)")) &&
        std::regex_search(text, m2, std::regex("websocket on ws://127\\.0\\.0\\.1:([0-9]+)/"))) {
      udp_port = std::stoi(m1[1]);
      ws_port = std::stoi(m2[1]);
    }
  }
}

ServeWsProcess::~ServeWsProcess() { join(); }

void ServeWsProcess::join() {
  if (thread_.joinable()) thread_.join();
}

std::string ServeWsProcess::log() const { return fs::exists(err_) ? read_file(err_) : "no " + err_.string(); }

WsClient::WsClient(int port) {
  fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  connected_ = fd_ >= 0 && ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
}

WsClient::~WsClient() {
  if (fd_ >= 0) ::close(fd_);
}

bool WsClient::fill(std::size_t want, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (in_.size() < want) {
    if (std::chrono::steady_clock::now() > until) return false;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 20) <= 0) continue;
    char buf[65536];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n <= 0) return false;
    in_.append(buf, static_cast<std::size_t>(n));
  }
  return true;
}

std::string WsClient::handshake(double seconds) {
  const std::string req =
      "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
  EXPECT_EQ(::send(fd_, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (in_.find("\r\n\r\n") == std::string::npos && std::chrono::steady_clock::now() < until)
    if (!fill(in_.size() + 1, seconds)) break;
  const auto end = in_.find("\r\n\r\n");
  if (end == std::string::npos) return in_;
  std::string head = in_.substr(0, end + 4);
  in_.erase(0, end + 4);
  return head;
}

std::optional<std::string> WsClient::message(double seconds) {
  if (!fill(2, seconds)) return std::nullopt;
  const auto u = [&](std::size_t i) { return static_cast<std::uint64_t>(static_cast<unsigned char>(in_[i])); };
  std::uint64_t len = u(1) & 0x7F;
  std::size_t head = 2;
  if (len == 126) {
    if (!fill(4, seconds)) return std::nullopt;
    len = (u(2) << 8) | u(3);
    head = 4;
  } else if (len == 127) {
    if (!fill(10, seconds)) return std::nullopt;
    len = 0;
    for (int i = 0; i < 8; ++i) len = (len << 8) | u(2 + i);
    head = 10;
  }
  if (!fill(head + len, seconds)) return std::nullopt;
  EXPECT_EQ(u(0), 0x81u) << "FIN + text";
  std::string payload = in_.substr(head, len);
  in_.erase(0, head + len);
  return payload;
}

}  // namespace omc::test
