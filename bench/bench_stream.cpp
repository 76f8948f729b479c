// Live-stream protocol costs: encode/decode of FRAME (41 markers) and RESULT
// (31 joints, 41 markers), and one frame through StreamServer without the
// socket wait (decode + label mapping + solve + RESULT encode + sendto).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "openmocap/solver/take_solve.hpp"
#include "openmocap/stream/client.hpp"
#include "openmocap/stream/protocol.hpp"
#include "openmocap/stream/server.hpp"

using namespace omc;
using namespace omc::stream;

namespace {
Frame make_frame(int k) {
  Frame f;
  f.session = 1;
  f.frame = 12345;
  f.visible.resize(k);
  f.positions.resize(static_cast<std::size_t>(k) * 3);
  for (int i = 0; i < k; ++i) {
    f.visible[i] = i % 5 != 0;
    for (int c = 0; c < 3; ++c) f.positions[i * 3 + c] = f.visible[i] ? 0.01f * i + c : 0.0f;
  }
  return f;
}
Result make_result(int j, int k) {
  Result r;
  r.joints.assign(static_cast<std::size_t>(j) * 3, 0.5f);
  r.rotations.assign(static_cast<std::size_t>(j) * 4, 0.5f);
  r.markers.assign(static_cast<std::size_t>(k) * 3, 0.25f);
  return r;
}
}  // namespace

static void BM_EncodeFrame41(benchmark::State& st) {
  const Frame f = make_frame(41);
  std::vector<std::uint8_t> out;
  for (auto _ : st) {
    encode(f, out);
    benchmark::DoNotOptimize(out.data());
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations() * out.size()));
}
BENCHMARK(BM_EncodeFrame41);

static void BM_DecodeFrame41(benchmark::State& st) {
  std::vector<std::uint8_t> p;
  encode(make_frame(41), p);
  Message m;
  for (auto _ : st) {
    benchmark::DoNotOptimize(decode(p, m));
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations() * p.size()));
}
BENCHMARK(BM_DecodeFrame41);

static void BM_EncodeResult31x41(benchmark::State& st) {
  const Result r = make_result(31, 41);
  std::vector<std::uint8_t> out;
  for (auto _ : st) {
    encode(r, out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_EncodeResult31x41);

static void BM_DecodeResult31x41(benchmark::State& st) {
  std::vector<std::uint8_t> p;
  encode(make_result(31, 41), p);
  Message m;
  for (auto _ : st) benchmark::DoNotOptimize(decode(p, m));
}
BENCHMARK(BM_DecodeResult31x41);

// The server's whole per-frame path except waiting for the datagram.
static void BM_ServerFrame(benchmark::State& st) {
  const auto dir = default_model_dir();
  if (!std::filesystem::exists(model_card_path(dir))) {
    st.SkipWithError("no default model");
    return;
  }
  const SolverModel model = SolverModel::load(dir);
  ServerOptions o;
  o.bind = "127.0.0.1:0";
  StreamServer server(model, o);
  UdpSocket sink(Endpoint::parse("127.0.0.1:0"));  // receives the RESULTs (never read)
  const Endpoint me = sink.local();
  const FrameSource src = FrameSource::synthetic(model.config(), 64, 240, 0.2, 1);
  Labels labels{7, src.labels};
  std::vector<std::uint8_t> p;
  encode(labels, p);
  server.ingest(p, me, StreamServer::Clock::now());
  Frame f;
  f.session = 7;
  const int k = src.markers();
  std::uint64_t n = 0;
  std::vector<std::uint8_t> buf(kMaxPacketSize + 1);
  for (auto _ : st) {
    const std::size_t at = n % 64;
    f.frame = n++;
    f.visible.assign(src.visible.begin() + at * k, src.visible.begin() + (at + 1) * k);
    f.positions.assign(src.positions.begin() + at * k * 3, src.positions.begin() + (at + 1) * k * 3);
    encode(f, p);
    server.ingest(p, me, StreamServer::Clock::now());
    server.solve_pending();
    // Keep the sink's buffer from filling (drops would not cost the server).
    Endpoint from;
    while (sink.receive(buf, from, 0) >= 0) {
    }
  }
}
BENCHMARK(BM_ServerFrame)->Unit(benchmark::kMillisecond);

// Is a micro-batch cheaper per frame than single frames with this model?
// items/s = frames/s on one thread.
static void BM_DefaultModelBatch(benchmark::State& st) {
  const auto dir = default_model_dir();
  if (!std::filesystem::exists(model_card_path(dir))) {
    st.SkipWithError("no default model");
    return;
  }
  const SolverModel model = SolverModel::load(dir);
  const int n = static_cast<int>(st.range(0)), k = model.num_markers();
  const FrameSource src = FrameSource::synthetic(model.config(), n, 240, 0.2, 1);
  std::vector<Vec3f> m(static_cast<std::size_t>(n) * k);
  for (std::size_t i = 0; i < m.size(); ++i)
    m[i] = Vec3f(src.positions[i * 3], src.positions[i * 3 + 1], src.positions[i * 3 + 2]);
  SolverModel::Workspace ws;
  std::vector<SolverModel::Output> out;
  SolverModel::Output one;
  for (auto _ : st) {
    if (n == 1)
      model.solve(m.data(), src.visible.data(), one, ws);
    else
      model.solve_batch(m.data(), src.visible.data(), n, out, ws);
  }
  st.SetItemsProcessed(st.iterations() * n);
}
BENCHMARK(BM_DefaultModelBatch)->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
