// Loopback tests of StreamServer: a server thread on an ephemeral port, a
// test socket that sends valid, duplicate, late, out-of-order and malformed
// datagrams, and checks of every counter and of the results against
// SolverModel::solve on the same frames.
#include "openmocap/stream/server.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>
#include <numeric>
#include <random>
#include <thread>

#include "openmocap/solver/take_solve.hpp"
#include "openmocap/stream/client.hpp"
#include "openmocap/stream/udp.hpp"

namespace omc::stream {
namespace {

const SolverModel* default_model() {
  static const SolverModel* m = [] () -> const SolverModel* {
    const auto dir = default_model_dir();
    if (!std::filesystem::exists(model_card_path(dir))) return nullptr;
    return new SolverModel(SolverModel::load(dir));
  }();
  return m;
}

#define REQUIRE_MODEL()                                                        \
  const SolverModel* model_ptr = default_model();                              \
  if (!model_ptr) GTEST_SKIP() << "no model at " << default_model_dir();       \
  const SolverModel& model = *model_ptr

// A test peer: sends datagrams to the server and waits for typed replies.
struct Peer {
  UdpSocket sock{Endpoint::parse("127.0.0.1:0")};
  Endpoint server;
  std::vector<std::uint8_t> buf = std::vector<std::uint8_t>(kMaxPacketSize + 1);

  void send(const Message& m) {
    std::vector<std::uint8_t> p;
    encode(m, p);
    ASSERT_TRUE(sock.send_to(p, server));
  }
  void send_raw(const std::vector<std::uint8_t>& p) { ASSERT_TRUE(sock.send_to(p, server)); }
  template <class T>
  T wait_for(int timeout_ms = 5000) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < until) {
      Endpoint from;
      const long n = sock.receive(buf, from, 50);
      if (n < 0) continue;
      Message m;
      if (decode(std::span(buf.data(), static_cast<std::size_t>(n)), m) != DecodeError::ok) continue;
      if (auto* t = std::get_if<T>(&m)) return *t;
    }
    ADD_FAILURE() << "no reply of the expected type within " << timeout_ms << " ms";
    return T{};
  }
};

// Frames in the model's order from the synthetic source; on the wire the
// labels are permuted, prefixed and followed by one extra label.
struct WireLayout {
  std::vector<int> model_of_wire;  ///< wire index -> model marker (-1 extra)
  Labels labels;
};

WireLayout make_layout(const SolverModel& model, std::uint32_t session) {
  WireLayout w;
  const int k = model.num_markers();
  w.model_of_wire.resize(k);
  std::iota(w.model_of_wire.begin(), w.model_of_wire.end(), 0);
  std::mt19937 rng(5);
  std::shuffle(w.model_of_wire.begin(), w.model_of_wire.end(), rng);
  w.model_of_wire.push_back(-1);
  w.labels.session = session;
  for (int m : w.model_of_wire)
    w.labels.labels.push_back(m < 0 ? "Subject:EXTRA" : "Subject:" + model.config().marker_names[m]);
  return w;
}

Frame wire_frame(const FrameSource& src, const WireLayout& w, std::uint32_t session, std::uint64_t number) {
  const int k = src.markers();
  const std::size_t f = number % static_cast<std::uint64_t>(src.frames);
  Frame fr;
  fr.session = session;
  fr.frame = number;
  fr.capture_time_ns = 1000 + number;
  for (int m : w.model_of_wire) {
    if (m < 0) {  // the extra marker is visible, somewhere far away
      fr.visible.push_back(1);
      fr.positions.insert(fr.positions.end(), {5.0f, 5.0f, 5.0f});
      continue;
    }
    fr.visible.push_back(src.visible[f * k + m]);
    for (int c = 0; c < 3; ++c) fr.positions.push_back(src.positions[(f * k + m) * 3 + c]);
  }
  return fr;
}

void expect_matches_direct_solve(const SolverModel& model, const FrameSource& src, const Result& r) {
  const int k = model.num_markers(), j = model.num_joints();
  const std::size_t f = r.frame % static_cast<std::uint64_t>(src.frames);
  std::vector<Vec3f> markers(k);
  std::vector<std::uint8_t> vis(k);
  for (int i = 0; i < k; ++i) {
    vis[i] = src.visible[f * k + i];
    markers[i] = vis[i] ? Vec3f(src.positions[(f * k + i) * 3], src.positions[(f * k + i) * 3 + 1],
                                src.positions[(f * k + i) * 3 + 2])
                        : Vec3f::Zero();
  }
  SolverModel::Workspace ws;
  SolverModel::Output out;
  model.solve(markers.data(), vis.data(), out, ws);
  ASSERT_EQ(r.joints.size(), static_cast<std::size_t>(j) * 3);
  ASSERT_EQ(r.markers.size(), static_cast<std::size_t>(k) * 3);
  EXPECT_EQ((r.flags & result_valid) != 0, out.valid);
  EXPECT_EQ(r.num_visible, out.num_visible);
  double worst = 0;
  for (int i = 0; i < j; ++i) {
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(r.joints[i * 3 + c] - out.joints[i][c]));
    // q and -q are the same rotation.
    const Quat& q = out.joint_rotations[i];
    const double dot = r.rotations[i * 4] * q.w() + r.rotations[i * 4 + 1] * q.x() + r.rotations[i * 4 + 2] * q.y() +
                       r.rotations[i * 4 + 3] * q.z();
    worst = std::max(worst, 1.0 - std::abs(dot));
  }
  for (int i = 0; i < k; ++i)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(r.markers[i * 3 + c] - out.markers[i][c]));
  EXPECT_LT(worst, 1e-5) << "frame " << r.frame;
}

TEST(StreamServer, CountsEveryKindOfDatagramExactlyAndMatchesDirectSolve) {
  REQUIRE_MODEL();
  std::atomic<bool> stop{false};
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  o.stop = &stop;
  StreamServer server(model, o);
  std::thread th([&] { server.run(); });
  struct Joiner {
    std::atomic<bool>& s;
    std::thread& t;
    ~Joiner() {
      s = true;
      if (t.joinable()) t.join();
    }
  } joiner{stop, th};

  Peer peer;
  peer.server = server.local();
  const std::uint32_t session = 77;
  const FrameSource src = FrameSource::synthetic(model.config(), 64, 240.0, 0.2, 3);
  const WireLayout w = make_layout(model, session);

  // A frame before any LABELS: counted, and the server asks for them.
  peer.send(wire_frame(src, w, session, 0));
  EXPECT_EQ(peer.wait_for<LabelsRequest>().session, session);

  peer.send(w.labels);
  const ModelInfo info = peer.wait_for<ModelInfo>();
  EXPECT_EQ(info.matched, model.num_markers());
  EXPECT_EQ(info.joint_names, model.config().joint_names);
  EXPECT_EQ(info.marker_names, model.config().marker_names);

  // Frames 0..19 one at a time: one result each, same numbers, same solve.
  for (std::uint64_t f = 0; f < 20; ++f) {
    peer.send(wire_frame(src, w, session, f));
    const Result r = peer.wait_for<Result>();
    ASSERT_EQ(r.frame, f);
    EXPECT_EQ(r.capture_time_ns, 1000 + f);
    EXPECT_EQ(r.flags & result_out_of_order, 0);
    expect_matches_direct_solve(model, src, r);
  }
  // Duplicates (2), a jump to 25 (5 skipped), then two late frames.
  peer.send(wire_frame(src, w, session, 10));
  peer.send(wire_frame(src, w, session, 19));
  peer.send(wire_frame(src, w, session, 25));
  EXPECT_EQ(peer.wait_for<Result>().frame, 25u);
  peer.send(wire_frame(src, w, session, 22));
  peer.send(wire_frame(src, w, session, 21));
  // Malformed (6): garbage, empty, oversized, bad magic, truncated, bad mask.
  std::vector<std::uint8_t> good;
  encode(wire_frame(src, w, session, 26), good);
  peer.send_raw({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15});
  peer.send_raw({});
  peer.send_raw(std::vector<std::uint8_t>(kMaxPacketSize + 100, 0x4F));
  auto bad = good;
  bad[1] = 'X';
  peer.send_raw(bad);
  bad.assign(good.begin(), good.end() - 5);
  peer.send_raw(bad);
  bad = good;
  bad[kHeaderSize + 20 + (good[kHeaderSize + 16] - 1) / 8] |= 0x80;  // 42 markers: padding bit 7 of byte 5
  peer.send_raw(bad);
  // Wrong marker count for the session's labels (1), a RESULT sent to the server (ignored, 1).
  Frame shorter = wire_frame(src, w, session, 27);
  shorter.visible.pop_back();
  shorter.positions.resize(shorter.positions.size() - 3);
  peer.send(shorter);
  Result stray;  // a valid message of a type the server does not take
  stray.joints = {0, 0, 0};
  stray.rotations = {1, 0, 0, 0};
  stray.markers = {0, 0, 0};
  peer.send(stray);
  peer.send(StatsRequest{session});
  const Stats st = peer.wait_for<Stats>();
  const auto& c = st.counters;
  EXPECT_EQ(c[stat_solved], 21u);
  EXPECT_EQ(c[stat_results_sent], 21u);
  EXPECT_EQ(c[stat_duplicate], 2u);
  EXPECT_EQ(c[stat_late], 2u);
  EXPECT_EQ(c[stat_skipped], 5u);
  EXPECT_EQ(c[stat_malformed], 6u);
  EXPECT_EQ(c[stat_no_labels], 1u);
  EXPECT_EQ(c[stat_layout_mismatch], 1u);
  EXPECT_EQ(c[stat_out_of_order], 0u);
  EXPECT_EQ(c[stat_control], 2u);  // LABELS, STATS_REQUEST
  EXPECT_EQ(c[stat_ignored], 1u);
  EXPECT_EQ(c[stat_received], 1u + 1 + 20 + 3 + 2 + 6 + 1 + 1 + 1);
  EXPECT_EQ(c[stat_received], c[stat_solved] + c[stat_duplicate] + c[stat_late] + c[stat_malformed] +
                                  c[stat_no_labels] + c[stat_layout_mismatch] + c[stat_ignored] + c[stat_control]);
  stop = true;
  th.join();
  const ServerSummary s = server.summary();
  EXPECT_EQ(s.malformed_by_kind[static_cast<int>(DecodeError::too_short)], 1u);
  EXPECT_EQ(s.malformed_by_kind[static_cast<int>(DecodeError::too_large)], 1u);
  EXPECT_EQ(s.malformed_by_kind[static_cast<int>(DecodeError::bad_magic)], 2u);
  EXPECT_EQ(s.malformed_by_kind[static_cast<int>(DecodeError::length_mismatch)], 1u);
  EXPECT_EQ(s.malformed_by_kind[static_cast<int>(DecodeError::bad_mask)], 1u);
  EXPECT_EQ(s.latency.count, 21);
}

TEST(StreamServer, BatchSolvesOutOfOrderFramesInOrderAndFlagsThem) {
  REQUIRE_MODEL();
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  o.mode = SolveMode::batch;
  o.threads = 2;
  StreamServer server(model, o);
  Peer peer;
  peer.server = server.local();
  const Endpoint me = peer.sock.local();
  const std::uint32_t session = 5;
  const FrameSource src = FrameSource::synthetic(model.config(), 16, 240.0, 0.1, 9);
  const WireLayout w = make_layout(model, session);
  auto feed = [&](const Message& m) {
    std::vector<std::uint8_t> p;
    encode(m, p);
    server.ingest(p, me, StreamServer::Clock::now());
  };
  feed(w.labels);
  (void)peer.wait_for<ModelInfo>();
  // One batch: 3, 1, 2, 0, 1 (duplicate), then solve.
  for (std::uint64_t f : {3, 1, 2, 0, 1}) feed(wire_frame(src, w, session, f));
  EXPECT_EQ(server.pending(), 4u);
  EXPECT_EQ(server.solve_pending(), 4);
  std::vector<std::uint64_t> order;
  std::vector<bool> ooo;
  for (int i = 0; i < 4; ++i) {
    const Result r = peer.wait_for<Result>();
    order.push_back(r.frame);
    ooo.push_back(r.flags & result_out_of_order);
    expect_matches_direct_solve(model, src, r);
  }
  EXPECT_EQ(order, (std::vector<std::uint64_t>{0, 1, 2, 3}));
  EXPECT_EQ(ooo, (std::vector<bool>{true, true, true, false}));
  // After the batch, 2 is late (solved already counts as duplicate: it was seen).
  feed(wire_frame(src, w, session, 2));
  EXPECT_EQ(server.pending(), 0u);
  const auto& c = server.counters();
  EXPECT_EQ(c[stat_out_of_order], 3u);
  EXPECT_EQ(c[stat_duplicate], 2u);
  EXPECT_EQ(c[stat_late], 0u);
  // A never-seen frame older than the newest solved is late.
  feed(wire_frame(src, w, session, 10));
  server.solve_pending();
  feed(wire_frame(src, w, session, 7));
  EXPECT_EQ(server.counters()[stat_late], 1u);
  EXPECT_EQ(server.counters()[stat_skipped], 6u);
}

TEST(StreamServer, ReplyToSendsEverythingToTheGivenAddress) {
  REQUIRE_MODEL();
  Peer viewer;  // receives; never sends
  std::atomic<bool> stop{false};
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  o.reply_to = viewer.sock.local().to_string();
  o.stop = &stop;
  StreamServer server(model, o);
  std::thread th([&] { server.run(); });
  Peer sender;
  sender.server = server.local();
  const FrameSource src = FrameSource::synthetic(model.config(), 4, 240.0, 0.1, 1);
  sender.send(Labels{3, src.labels});
  EXPECT_EQ(viewer.wait_for<ModelInfo>().matched, model.num_markers());
  Frame f;
  f.session = 3;
  f.frame = 9;
  f.visible.assign(src.visible.begin(), src.visible.begin() + src.markers());
  f.positions.assign(src.positions.begin(), src.positions.begin() + src.markers() * 3);
  sender.send(f);
  EXPECT_EQ(viewer.wait_for<Result>().frame, 9u);
  // Nothing went back to the sender.
  Endpoint from;
  EXPECT_LT(sender.sock.receive(sender.buf, from, 100), 0);
  stop = true;
  th.join();
}

TEST(StreamServer, SessionTableIsBounded) {
  REQUIRE_MODEL();
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  StreamServer server(model, o);
  UdpSocket sink(Endpoint::parse("127.0.0.1:0"));
  const FrameSource src = FrameSource::synthetic(model.config(), 4, 240.0, 0.0, 1);
  auto feed = [&](const Message& m) {
    std::vector<std::uint8_t> p;
    encode(m, p);
    server.ingest(p, sink.local(), StreamServer::Clock::now());
  };
  // 100 sessions announce labels; only the most recent 64 are kept.
  for (std::uint32_t id = 1; id <= 100; ++id) {
    feed(Labels{id, src.labels});
    std::this_thread::sleep_for(std::chrono::microseconds(20));  // distinct activity times
  }
  Frame f;
  f.frame = 0;
  f.visible.assign(src.visible.begin(), src.visible.begin() + src.markers());
  f.positions.assign(src.positions.begin(), src.positions.begin() + src.markers() * 3);
  f.session = 1;  // forgotten
  feed(f);
  EXPECT_EQ(server.counters()[stat_no_labels], 1u);
  f.session = 100;  // kept
  feed(f);
  EXPECT_EQ(server.pending(), 1u);
}

// Runs `server` on a thread while run_client sends `source` to it.
ClientReport run_client_against(StreamServer& server, std::atomic<bool>& stop, const FrameSource& source,
                                ClientOptions co) {
  std::thread th([&] { server.run(); });
  co.target = server.local().to_string();
  ClientReport rep;
  try {
    rep = run_client(source, co);
  } catch (...) {
    stop = true;
    th.join();
    throw;
  }
  stop = true;
  th.join();
  return rep;
}

TEST(StreamServer, ClientGetsAResultForEveryFrameTheServerDidNotCountAsDropped) {
  REQUIRE_MODEL();
  std::atomic<bool> stop{false};
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  o.stop = &stop;
  o.mode = SolveMode::batch;
  StreamServer server(model, o);
  ClientOptions co;
  co.rate_hz = 200;
  co.max_frames = 120;
  co.reorder = 0.1;
  co.loss = 0.05;
  co.label_prefix = "Daniel:";
  co.drain_s = 0.3;
  const ClientReport rep =
      run_client_against(server, stop, FrameSource::synthetic(model.config(), 50, 200.0, 0.1, 2), co);
  EXPECT_EQ(rep.model_matched, model.num_markers());
  EXPECT_GT(rep.not_sent_loss, 0);
  EXPECT_GT(rep.reordered, 0);
  EXPECT_EQ(rep.sent + rep.not_sent_loss, 120);
  ASSERT_TRUE(rep.server_stats.has_value());
  const auto& c = rep.server_stats->counters;
  // Loopback loses nothing: each frame sent was solved or counted late.
  EXPECT_EQ(static_cast<std::uint64_t>(rep.sent), c[stat_solved] + c[stat_late]);
  EXPECT_EQ(static_cast<std::uint64_t>(rep.results), c[stat_solved]);
  EXPECT_EQ(static_cast<std::uint64_t>(rep.lost), c[stat_late]);
  EXPECT_EQ(rep.duplicate_results, 0);
  EXPECT_EQ(rep.unexpected, 0);
  EXPECT_EQ(rep.e2e.count, rep.results);
  EXPECT_GT(rep.e2e.p50_ms, 0.0);
}

// The per-stage times (kernel arrival, read, solve, send) are kept for every
// answered frame, in causal order, on one clock that client and server share.
TEST(StreamServer, StageTimesOfEveryResultAreOrderedOnBothSides) {
  REQUIRE_MODEL();
  std::atomic<bool> stop{false};
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  o.stop = &stop;
  o.trace = true;
  StreamServer server(model, o);
  ClientOptions co;
  co.rate_hz = 200;
  co.max_frames = 40;
  co.drain_s = 0.3;
  co.trace = true;
  const ClientReport rep =
      run_client_against(server, stop, FrameSource::synthetic(model.config(), 20, 200.0, 0.1, 3), co);
  ASSERT_EQ(rep.results, 40);
  ASSERT_EQ(rep.trace.size(), 40u);
  EXPECT_EQ(rep.receive_wait.count, 40);
  const ServerSummary sum = server.summary();
  EXPECT_EQ(sum.queue.count, 40);
  const auto& st = server.traces();
  ASSERT_EQ(st.size(), 40u);
  std::map<std::uint64_t, FrameTrace> by_frame;
  for (const FrameTrace& t : st) {
    EXPECT_LE(t.arrived_ns, t.received_ns);
    EXPECT_LE(t.received_ns, t.solve_start_ns);
    EXPECT_LT(t.solve_start_ns, t.solve_end_ns);
    EXPECT_LE(t.solve_end_ns, t.sent_ns);
    by_frame[t.frame] = t;
  }
  ASSERT_EQ(by_frame.size(), 40u);
  for (const ClientFrameTrace& c : rep.trace) {
    ASSERT_TRUE(by_frame.count(c.frame)) << c.frame;
    const FrameTrace& t = by_frame[c.frame];
    EXPECT_EQ(static_cast<std::int64_t>(t.capture_ns), c.scheduled_ns);
    EXPECT_LE(c.scheduled_ns, c.sent_ns);
    EXPECT_LE(c.sent_ns, t.arrived_ns);       // the FRAME left before the server's kernel had it
    EXPECT_LE(t.solve_end_ns, c.arrived_ns);  // and the RESULT came after its solve
    EXPECT_LE(c.arrived_ns, c.read_ns);
    EXPECT_EQ(c.server_latency_ns > 0, true);
  }
  std::ostringstream csv_server, csv_client;
  StreamServer::write_trace(csv_server, st);
  rep.write_trace(csv_client);
  auto lines = [](const std::string& text) { return std::count(text.begin(), text.end(), '\n'); };
  EXPECT_EQ(lines(csv_server.str()), 41);
  EXPECT_EQ(lines(csv_client.str()), 41);
  EXPECT_EQ(csv_server.str().rfind("session,frame,capture_ns,arrived_ns,received_ns,", 0), 0u);
  EXPECT_EQ(csv_client.str().rfind("frame,scheduled_ns,sent_ns,arrived_ns,read_ns,", 0), 0u);
}

// Without trace the server keeps no per-frame records beyond the latencies.
TEST(StreamServer, NoTraceUnlessAsked) {
  REQUIRE_MODEL();
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  StreamServer server(model, o);
  EXPECT_TRUE(server.traces().empty());
}

}  // namespace
}  // namespace omc::stream
