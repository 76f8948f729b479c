// openmocap serve --ws with stream-client on loopback: a raw WebSocket
// client (plain POSIX sockets, RFC 6455 by hand) receives the hello and
// result messages whose frame numbers are ones the client sent.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include "openmocap/core/file.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

// Blocking client with a deadline per read.
struct WsClient {
  int fd = -1;
  std::string in;
  explicit WsClient(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
  }
  ~WsClient() { ::close(fd); }
  bool fill(std::size_t want, double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (in.size() < want) {
      if (std::chrono::steady_clock::now() > until) return false;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      char buf[65536];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return false;
      in.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }
  std::string handshake() {
    const std::string req =
        "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    EXPECT_EQ(::send(fd, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (in.find("\r\n\r\n") == std::string::npos && std::chrono::steady_clock::now() < until)
      if (!fill(in.size() + 1, 5)) break;
    const auto end = in.find("\r\n\r\n");
    if (end == std::string::npos) return in;
    std::string head = in.substr(0, end + 4);
    in.erase(0, end + 4);
    return head;
  }
  // One server text message (unmasked, unfragmented); nullopt on timeout.
  std::optional<std::string> message(double seconds) {
    if (!fill(2, seconds)) return std::nullopt;
    const auto u = [&](std::size_t i) { return static_cast<std::uint64_t>(static_cast<unsigned char>(in[i])); };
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
    std::string payload = in.substr(head, len);
    in.erase(0, head + len);
    return payload;
  }
};

TEST(CliServeWs, BrowserClientGetsHelloAndResults) {
  const auto dir = test::temp_dir("cli_serve_ws");
  const std::string cli = quote(test::cli_path());
  const fs::path err = dir / "serve.err";
  // The server ends itself 1.5 s after the client's last datagram.
  const std::string script = cli + " serve --bind 127.0.0.1:0 --ws 127.0.0.1:0 --ws-rate 30 --idle-exit 1.5 " +
                             "--duration 20 --json " + quote(dir / "serve.json") + " > /dev/null 2> " + quote(err) +
                             " &\nwait\n";
  write_file_atomic(dir / "serve.sh", script);
  std::thread server([&] { (void)test::run_command("bash " + quote(dir / "serve.sh")); });
  int udp_port = 0, ws_port = 0;
  for (int i = 0; i < 200 && ws_port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(err)) continue;
    const std::string text = read_file(err);
    std::smatch m1, m2;
    if (std::regex_search(text, m1, std::regex("listening on 127\\.0\\.0\\.1:([0-9]+)")) &&
        std::regex_search(text, m2, std::regex("websocket on ws://127\\.0\\.0\\.1:([0-9]+)/"))) {
      udp_port = std::stoi(m1[1]);
      ws_port = std::stoi(m2[1]);
    }
  }
  ASSERT_GT(ws_port, 0) << (fs::exists(err) ? read_file(err) : "no serve.err");

  {
    WsClient ws(ws_port);
    const std::string head = ws.handshake();
    ASSERT_EQ(head.rfind("HTTP/1.1 101", 0), 0u) << head;
    EXPECT_NE(head.find("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo="), std::string::npos);
    const auto hello_text = ws.message(5);
    ASSERT_TRUE(hello_text);
    const json hello = json::parse(*hello_text);
    EXPECT_EQ(hello["type"], "hello");
    const std::size_t J = hello["joint_names"].size(), K = hello["marker_names"].size();
    EXPECT_EQ(J, 31u);
    EXPECT_EQ(K, 41u);
    EXPECT_EQ(hello["parents"].size(), J);
    EXPECT_EQ(hello["fps"], 30.0);

    const int frames = 120;
    test::CommandResult client;
    std::thread sender([&] {
      client = test::run_command(cli + " stream-client --target 127.0.0.1:" + std::to_string(udp_port) +
                                 " --rate 120 --frames " + std::to_string(frames) + " --occlusion 0.2 --json " +
                                 quote(dir / "client.json"));
    });
    int results = 0;
    std::int64_t last_frame = -1;
    while (auto text = ws.message(5)) {
      const json m = json::parse(*text);
      if (m["type"] != "result") continue;
      ++results;
      const std::int64_t f = m["frame"];
      EXPECT_GE(f, 0);
      EXPECT_LT(f, frames) << "a frame number the client never sent";
      EXPECT_GT(f, last_frame) << "results come in frame order";
      last_frame = f;
      ASSERT_EQ(m["joints"].size(), J);
      ASSERT_EQ(m["rotations"].size(), J);
      ASSERT_EQ(m["markers"].size(), K);
      ASSERT_EQ(m["input"].size(), K);
      EXPECT_EQ(m["joints"][0].size(), 3u);
      EXPECT_EQ(m["rotations"][0].size(), 4u);
      int hidden = 0;
      for (const auto& p : m["input"]) hidden += p.is_null();
      EXPECT_LT(hidden, static_cast<int>(K));
      if (m["valid"] == true) {
        const double qn = m["rotations"][0][0].get<double>() * m["rotations"][0][0].get<double>() +
                          m["rotations"][0][1].get<double>() * m["rotations"][0][1].get<double>() +
                          m["rotations"][0][2].get<double>() * m["rotations"][0][2].get<double>() +
                          m["rotations"][0][3].get<double>() * m["rotations"][0][3].get<double>();
        EXPECT_NEAR(qn, 1.0, 1e-3);
      }
      if (f == frames - 1) break;
    }
    sender.join();
    EXPECT_EQ(client.exit_code, 0) << client.output;
    EXPECT_GE(results, 1);
    // 120 frames at 120 Hz take ~1 s: a 30/s throttle lets through ~30, never all.
    EXPECT_LT(results, frames);
  }
  server.join();
  const json s = json::parse(read_file(dir / "serve.json"));
  ASSERT_TRUE(s.contains("websocket")) << s.dump();
  const auto& w = s["websocket"];
  EXPECT_EQ(w["handshakes"], 1);
  EXPECT_GE(w["results"].get<int>(), 1);
  EXPECT_GT(w["throttled"].get<int>(), 0);
  EXPECT_EQ(w["results"].get<int>() + w["throttled"].get<int>() + w["unwatched"].get<int>(),
            s["counters"]["solved"].get<int>());
  EXPECT_EQ(w["dropped"], 0);
}

}  // namespace
}  // namespace omc
