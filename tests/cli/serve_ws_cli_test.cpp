// openmocap serve --ws with stream-client on loopback: a raw WebSocket
// client (tests/support/ws_test_client.hpp) receives the hello and result
// messages whose frame numbers are ones the client sent.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <thread>

#include "openmocap/core/file.hpp"
#include "test_data.hpp"
#include "ws_test_client.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

TEST(CliServeWs, BrowserClientGetsHelloAndResults) {
  const auto dir = test::temp_dir("cli_serve_ws");
  const std::string cli = quote(test::cli_path());
  // The server ends itself 1.5 s after the client's last datagram.
  test::ServeWsProcess server(dir, "--bind 127.0.0.1:0 --ws 127.0.0.1:0 --ws-rate 30 --idle-exit 1.5 --duration 20 "
                                   "--json " + quote(dir / "serve.json"));
  ASSERT_TRUE(server.started()) << server.log();
  const int udp_port = server.udp_port, ws_port = server.ws_port;

  {
    test::WsClient ws(ws_port);
    ASSERT_TRUE(ws.connected());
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
