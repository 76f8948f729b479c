// WebSocketServer over loopback TCP: a raw client does the RFC 6455
// handshake byte by byte, receives broadcast text frames and decodes them;
// bad handshakes and protocol violations are rejected without crashing.
#include "openmocap/stream/websocket.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <string>
#include <thread>

namespace omc::stream {
namespace {

// A blocking test client; pump() runs the server's poll() while it waits.
struct RawClient {
  int fd = -1;
  WebSocketServer& server;
  std::string in;
  explicit RawClient(WebSocketServer& s) : server(s) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    Endpoint e = s.local();
    EXPECT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&e.addr), sizeof e.addr), 0);
  }
  ~RawClient() {
    if (fd >= 0) ::close(fd);
  }
  void send_all(std::string_view bytes) {
    ASSERT_EQ(::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL), static_cast<ssize_t>(bytes.size()));
  }
  // Reads until pred(in) holds, the peer closes (returns false) or 2 s pass.
  template <class Pred>
  bool read_until(Pred pred) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (!pred(in)) {
      if (std::chrono::steady_clock::now() > until) return false;
      server.poll();
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 5) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return pred(in);
      in.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }
  std::string handshake(std::string_view key = "dGhlIHNhbXBsZSBub25jZQ==") {
    send_all(fmt_request(key));
    EXPECT_TRUE(read_until([](const std::string& s) { return s.find("\r\n\r\n") != std::string::npos; }));
    const auto end = in.find("\r\n\r\n");
    std::string head = in.substr(0, end + 4);
    in.erase(0, end + 4);
    return head;
  }
  static std::string fmt_request(std::string_view key) {
    return "GET /live HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: keep-alive, Upgrade\r\n"
           "Sec-WebSocket-Key: " + std::string(key) + "\r\nSec-WebSocket-Version: 13\r\n\r\n";
  }
  // Decodes one unmasked server frame; returns false if none arrived.
  bool frame(std::uint8_t& opcode, std::string& payload) {
    auto complete = [](const std::string& s) {
      if (s.size() < 2) return false;
      std::size_t len = static_cast<unsigned char>(s[1]) & 0x7F, head = 2;
      if (len == 126) {
        if (s.size() < 4) return false;
        len = (static_cast<unsigned char>(s[2]) << 8) | static_cast<unsigned char>(s[3]);
        head = 4;
      } else if (len == 127) {
        if (s.size() < 10) return false;
        len = 0;
        for (int i = 0; i < 8; ++i) len = (len << 8) | static_cast<unsigned char>(s[2 + i]);
        head = 10;
      }
      return s.size() >= head + len;
    };
    if (!read_until(complete)) return false;
    const auto* p = reinterpret_cast<const unsigned char*>(in.data());
    EXPECT_EQ(p[0] & 0x80, 0x80) << "FIN";
    EXPECT_EQ(p[1] & 0x80, 0) << "server frames are unmasked";
    opcode = p[0] & 0x0F;
    std::size_t len = p[1] & 0x7F, head = 2;
    if (len == 126) {
      len = (p[2] << 8) | p[3];
      head = 4;
    } else if (len == 127) {
      len = 0;
      for (int i = 0; i < 8; ++i) len = (len << 8) | p[2 + i];
      head = 10;
    }
    payload = in.substr(head, len);
    in.erase(0, head + len);
    return true;
  }
  // A masked client frame (RFC 6455 5.3).
  void send_frame(std::uint8_t opcode, std::string_view payload, bool mask = true) {
    std::string f;
    f += static_cast<char>(0x80 | opcode);
    f += static_cast<char>((mask ? 0x80 : 0) | payload.size());
    const unsigned char key[4] = {0x12, 0x34, 0x56, 0x78};
    if (mask) f.append(reinterpret_cast<const char*>(key), 4);
    for (std::size_t i = 0; i < payload.size(); ++i)
      f += static_cast<char>(payload[i] ^ (mask ? key[i & 3] : 0));
    send_all(f);
  }
  // True when the server hangs up (EOF) within 2 s; data before it is kept.
  bool closed_by_server() {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (std::chrono::steady_clock::now() < until) {
      server.poll();
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 5) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) return true;
      in.append(buf, static_cast<std::size_t>(n));
    }
    return false;
  }
};

TEST(WebSocket, AcceptValueOfRfc6455Example) {
  EXPECT_EQ(websocket_accept("dGhlIHNhbXBsZSBub25jZQ=="), "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");
}

TEST(WebSocket, FrameLengthEncodings) {
  EXPECT_EQ(websocket_frame("hi"), (std::vector<std::uint8_t>{0x81, 2, 'h', 'i'}));
  const auto mid = websocket_frame(std::string(300, 'x'));
  ASSERT_EQ(mid.size(), 304u);
  EXPECT_EQ(mid[1], 126);
  EXPECT_EQ((mid[2] << 8) | mid[3], 300);
  const auto big = websocket_frame(std::string(70000, 'x'));
  ASSERT_EQ(big.size(), 70010u);
  EXPECT_EQ(big[1], 127);
  EXPECT_EQ((big[7] << 16) | (big[8] << 8) | big[9], 70000);
}

TEST(WebSocket, HandshakeHelloAndBroadcast) {
  WebSocketServer server(Endpoint::parse("127.0.0.1:0"));
  server.set_hello(R"({"type":"hello"})");
  RawClient c(server);
  const std::string head = c.handshake();
  EXPECT_EQ(head.rfind("HTTP/1.1 101", 0), 0u) << head;
  EXPECT_NE(head.find("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"), std::string::npos) << head;
  std::uint8_t op = 0;
  std::string payload;
  ASSERT_TRUE(c.frame(op, payload));
  EXPECT_EQ(op, 0x1);
  EXPECT_EQ(payload, R"({"type":"hello"})");
  EXPECT_EQ(server.clients(), 1);

  const std::string big = R"({"type":"result","pad":")" + std::string(1000, 'a') + "\"}";
  EXPECT_EQ(server.broadcast(big), 1);
  EXPECT_EQ(server.broadcast("second"), 1);
  ASSERT_TRUE(c.frame(op, payload));
  EXPECT_EQ(payload, big);
  ASSERT_TRUE(c.frame(op, payload));
  EXPECT_EQ(payload, "second");

  // A new hello goes at once to connected clients.
  server.set_hello("hello2");
  ASSERT_TRUE(c.frame(op, payload));
  EXPECT_EQ(payload, "hello2");

  // ping -> pong with the same payload; close is echoed and the server hangs up.
  c.send_frame(0x9, "abc");
  ASSERT_TRUE(c.frame(op, payload));
  EXPECT_EQ(op, 0xA);
  EXPECT_EQ(payload, "abc");
  EXPECT_EQ(server.stats().pings, 1u);
  c.send_frame(0x1, "ignored text from the browser");
  c.send_frame(0x8, "\x03\xe8");
  ASSERT_TRUE(c.frame(op, payload));
  EXPECT_EQ(op, 0x8);
  EXPECT_EQ(payload, "\x03\xe8");
  EXPECT_TRUE(c.closed_by_server());
  server.poll();
  EXPECT_EQ(server.clients(), 0);
  EXPECT_EQ(server.stats().closed, 1u);
  EXPECT_EQ(server.stats().handshakes, 1u);
  EXPECT_EQ(server.broadcast("nobody"), 0);
}

TEST(WebSocket, BadHandshakesAreRejected) {
  WebSocketServer server(Endpoint::parse("127.0.0.1:0"));
  const char* bad[] = {
      "POST / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
      "Sec-WebSocket-Version: 13\r\n\r\n",
      "GET / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n\r\n",
      "GET / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: short\r\n"
      "Sec-WebSocket-Version: 13\r\n\r\n",
      "GET / HTTP/1.1\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
      "Sec-WebSocket-Version: 8\r\n\r\n",
      "\x16\x03\x01\x02garbage",  // e.g. TLS: rejected on its first bytes
  };
  int n = 0;
  for (const char* req : bad) {
    RawClient c(server);
    c.send_all(req);
    ASSERT_TRUE(c.read_until([](const std::string& s) { return s.find("\r\n\r\n") != std::string::npos; }))
        << "no answer to request " << n;
    EXPECT_EQ(c.in.rfind("HTTP/1.1 400", 0), 0u) << c.in;
    ++n;
  }
  {  // an endless request line is cut off at max_request_bytes
    RawClient c(server);
    c.send_all("GET /" + std::string(9000, 'a'));
    ASSERT_TRUE(c.read_until([](const std::string& s) { return s.find("\r\n\r\n") != std::string::npos; }));
    EXPECT_EQ(c.in.rfind("HTTP/1.1 400", 0), 0u);
    ++n;
  }
  server.poll();
  EXPECT_EQ(server.stats().rejected, static_cast<std::uint64_t>(n));
  EXPECT_EQ(server.stats().handshakes, 0u);
  EXPECT_EQ(server.clients(), 0);
  // The server still works after all that.
  RawClient ok(server);
  EXPECT_EQ(ok.handshake().rfind("HTTP/1.1 101", 0), 0u);
}

TEST(WebSocket, UnmaskedClientFrameClosesTheClient) {
  WebSocketServer server(Endpoint::parse("127.0.0.1:0"));
  RawClient c(server);
  c.handshake();
  c.send_frame(0x1, "not masked", /*mask=*/false);
  EXPECT_TRUE(c.closed_by_server());
  server.poll();
  EXPECT_EQ(server.clients(), 0);
  EXPECT_EQ(server.stats().closed, 1u);
}

TEST(WebSocket, SlowClientDropsMessagesInsteadOfBlocking) {
  WebSocketServer server(Endpoint::parse("127.0.0.1:0"));
  RawClient c(server);
  const int small = 4096;
  setsockopt(c.fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  c.handshake();
  // The client never reads: the kernel buffers fill, then messages drop.
  const std::string msg(64 * 1024, 'x');
  const auto t0 = std::chrono::steady_clock::now();
  int delivered = 0;
  for (int i = 0; i < 200; ++i) delivered += server.broadcast(msg);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 1.0) << "broadcast must not block on a full socket";
  EXPECT_LT(delivered, 200);
  EXPECT_EQ(server.stats().dropped, static_cast<std::uint64_t>(200 - delivered));
  EXPECT_EQ(server.stats().sent, static_cast<std::uint64_t>(delivered));
  EXPECT_EQ(server.clients(), 1);
}

TEST(WebSocket, IdleConnectionsTimeOutAndGarbageNeverCrashes) {
  WsOptions o;
  o.handshake_timeout_s = 0.2;
  o.max_clients = 4;
  WebSocketServer server(Endpoint::parse("127.0.0.1:0"), o);
  {
    RawClient idle(server);  // connects, never speaks
    EXPECT_TRUE(idle.closed_by_server());
  }
  EXPECT_EQ(server.stats().rejected, 1u);
  std::mt19937 rng(7);
  for (int round = 0; round < 40; ++round) {
    RawClient c(server);
    std::string junk(1 + rng() % 600, '\0');
    for (char& ch : junk) ch = static_cast<char>(rng());
    if (round % 2) {
      c.handshake();  // upgraded first: then the junk is read as client frames
      ASSERT_EQ(server.clients(), 1);
    }
    c.send_all(junk);
    for (int i = 0; i < 5; ++i) server.poll();
    server.broadcast("still here");
  }
  // Junk either closed its client or was waited on; a fresh client still works.
  RawClient ok(server);
  EXPECT_EQ(ok.handshake().rfind("HTTP/1.1 101", 0), 0u);
  server.broadcast("after the junk");
  std::uint8_t op = 0;
  std::string payload;
  ASSERT_TRUE(ok.frame(op, payload));
  EXPECT_EQ(payload, "after the junk");
}

}  // namespace
}  // namespace omc::stream
