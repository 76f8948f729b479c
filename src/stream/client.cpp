#include "openmocap/stream/client.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <cmath>
#include <ostream>
#include <random>
#include <thread>

#include "openmocap/core/error.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/stream/udp.hpp"

namespace omc::stream {

namespace {
using Clock = std::chrono::steady_clock;

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
}

Clock::time_point from_ns(std::uint64_t ns) {
  return Clock::time_point(std::chrono::duration_cast<Clock::duration>(std::chrono::nanoseconds(ns)));
}

// sleep_until wakes up to ~100 us late on a loaded machine; spin the rest.
void pace_until(Clock::time_point t) {
  const auto spin = std::chrono::microseconds(100);
  if (Clock::now() < t - spin) std::this_thread::sleep_until(t - spin);
  while (Clock::now() < t) {
  }
}

std::uint32_t to_u32_ns(std::int64_t ns) {
  return static_cast<std::uint32_t>(std::clamp<std::int64_t>(ns, 0, 0xFFFFFFFFll));
}
}  // namespace

FrameSource FrameSource::from_take(const std::filesystem::path& path, const SolverConfig& config) {
  const Take take = read_take(path, config);
  if (take.frames == 0) throw Error::in_file(path.string(), "stream-client: the take has no frames");
  FrameSource s;
  s.labels = config.marker_names;
  s.fps = take.fps;
  s.frames = take.frames;
  s.positions.assign(static_cast<std::size_t>(take.frames) * take.markers * 3, 0.0f);
  s.visible.assign(take.visible.begin(), take.visible.end());
  for (std::size_t i = 0; i < take.positions.size(); ++i) {
    if (!s.visible[i]) continue;
    for (int c = 0; c < 3; ++c) s.positions[i * 3 + c] = take.positions[i][c];
  }
  return s;
}

FrameSource FrameSource::synthetic(const SolverConfig& config, int frames, double fps, double occlusion,
                                   std::uint64_t seed) {
  const int k = config.num_markers();
  if (static_cast<int>(config.rest_markers.size()) != k || k == 0)
    throw Error("stream-client: the model has no rest markers to synthesise frames from");
  FrameSource s;
  s.labels = config.marker_names;
  s.fps = fps;
  s.frames = std::max(1, frames);
  s.positions.resize(static_cast<std::size_t>(s.frames) * k * 3);
  s.visible.resize(static_cast<std::size_t>(s.frames) * k);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int f = 0; f < s.frames; ++f) {
    const double t = f / fps;
    const double yaw = 0.6 * std::sin(2 * M_PI * 0.2 * t);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 offset(0.3 * std::sin(2 * M_PI * 0.5 * t), 0.2 * std::cos(2 * M_PI * 0.3 * t), 1.0);
    for (int i = 0; i < k; ++i) {
      const Vec3 p = R * config.rest_markers[i] + offset;
      const std::size_t at = static_cast<std::size_t>(f) * k + i;
      s.visible[at] = u(rng) >= occlusion ? 1 : 0;
      for (int c = 0; c < 3; ++c) s.positions[at * 3 + c] = s.visible[at] ? static_cast<float>(p[c]) : 0.0f;
    }
  }
  return s;
}

Json ClientReport::to_json() const {
  Json j{{"frames", frames},
         {"sent", sent},
         {"not_sent_loss", not_sent_loss},
         {"reordered", reordered},
         {"results", results},
         {"valid_results", valid_results},
         {"lost", lost},
         {"late_results", late_results},
         {"out_of_order_flags", out_of_order_flags},
         {"duplicate_results", duplicate_results},
         {"unexpected", unexpected},
         {"labels_sent", labels_sent},
         {"labels_requests", labels_requests},
         {"send_errors", send_errors},
         {"model_matched", model_matched},
         {"send_rate_hz", send_rate_hz},
         {"results_per_s", results_per_s},
         {"e2e_latency", e2e.to_json()},
         {"server_latency", server.to_json()},
         {"send_to_result_latency", send_to_result.to_json()},
         {"send_lag", send_lag.to_json()},
         {"receive_wait", receive_wait.to_json()}};
  if (server_stats) {
    Json c = Json::object();
    for (int i = 0; i < stat_count; ++i) c[std::string(stat_name(i))] = server_stats->counters[i];
    j["server_stats"] = c;
  }
  return j;
}

std::string ClientReport::to_text() const {
  std::string s = fmt::format(
      "stream-client: sent {} of {} frames at {:.1f} Hz ({} withheld by --loss, {} reordered), {} results "
      "({} valid), {:.1f} results/s\n",
      sent, frames, send_rate_hz, not_sent_loss, reordered, results, valid_results, results_per_s);
  s += fmt::format("  end-to-end latency ms (capture -> result): p50 {:.3f} p90 {:.3f} p99 {:.3f} max {:.3f}\n",
                   e2e.p50_ms, e2e.p90_ms, e2e.p99_ms, e2e.max_ms);
  s += fmt::format("  send -> result latency ms:                p50 {:.3f} p90 {:.3f} p99 {:.3f} max {:.3f}\n",
                   send_to_result.p50_ms, send_to_result.p90_ms, send_to_result.p99_ms, send_to_result.max_ms);
  s += fmt::format("  server latency ms (receive -> sent):      p50 {:.3f} p90 {:.3f} p99 {:.3f} max {:.3f}\n",
                   server.p50_ms, server.p90_ms, server.p99_ms, server.max_ms);
  s += fmt::format("  pacing lag ms: p50 {:.3f} p99 {:.3f} max {:.3f}\n", send_lag.p50_ms, send_lag.p99_ms,
                   send_lag.max_ms);
  s += fmt::format("  result arrival -> read ms: p50 {:.3f} p99 {:.3f} max {:.3f}\n", receive_wait.p50_ms,
                   receive_wait.p99_ms, receive_wait.max_ms);
  s += fmt::format(
      "  lost {} late {} out_of_order {} duplicate {} unexpected {} | labels sent {} (requested {}), model matched "
      "{}\n",
      lost, late_results, out_of_order_flags, duplicate_results, unexpected, labels_sent, labels_requests,
      model_matched);
  if (server_stats) {
    s += "  server:";
    for (int i = 0; i < stat_count; ++i) s += fmt::format(" {} {}", stat_name(i), server_stats->counters[i]);
    s += "\n";
  }
  return s;
}

void ClientReport::write_trace(std::ostream& out) const {
  out << "frame,scheduled_ns,sent_ns,arrived_ns,read_ns,server_latency_ns\n";
  for (const ClientFrameTrace& t : trace)
    out << fmt::format("{},{},{},{},{},{}\n", t.frame, t.scheduled_ns, t.sent_ns, t.arrived_ns, t.read_ns,
                       t.server_latency_ns);
}

ClientReport run_client(const FrameSource& source, const ClientOptions& opt) {
  const int k = source.markers();
  if (k == 0 || source.frames == 0) throw Error("stream-client: nothing to send (no markers or frames)");
  if (!(opt.rate_hz > 0)) throw Error("stream-client: --rate must be positive");
  const std::int64_t total =
      opt.max_frames > 0 ? opt.max_frames : std::max<std::int64_t>(1, std::llround(opt.rate_hz * opt.duration_s));
  const Endpoint target = Endpoint::parse(opt.target);
  UdpSocket sock(Endpoint::parse(opt.bind));
  std::mt19937_64 rng(opt.seed);
  const std::uint32_t session = opt.session ? opt.session : static_cast<std::uint32_t>(std::random_device{}() | 1u);

  Labels labels;
  labels.session = session;
  for (const auto& l : source.labels) labels.labels.push_back(opt.label_prefix + l);
  std::vector<std::uint8_t> labels_packet;
  encode(labels, labels_packet);

  ClientReport rep;
  rep.frames = total;
  // Actual send time of each frame (ns, 0 = not sent), written by the sender
  // thread before the datagram leaves, read by the receiver when its RESULT
  // arrives (atomic: the two threads touch the same slots).
  std::vector<std::atomic<std::uint64_t>> sent_at(static_cast<std::size_t>(total));
  for (auto& a : sent_at) a.store(0, std::memory_order_relaxed);
  std::atomic<std::int64_t> labels_sent{0}, labels_requests{0};
  std::atomic<bool> done{false}, got_stats{false};
  std::mutex send_mutex;  // the receive thread answers LABELS_REQUEST too
  auto send_packet = [&](const std::vector<std::uint8_t>& p) {
    std::lock_guard lock(send_mutex);
    return sock.send_to(p, target);
  };

  // Receive thread: owns everything it records until joined.
  std::vector<std::uint8_t> got(static_cast<std::size_t>(total), 0);
  std::vector<std::uint32_t> e2e, server, wire, wait;
  e2e.reserve(static_cast<std::size_t>(total));
  wait.reserve(static_cast<std::size_t>(total));
  if (opt.trace) rep.trace.reserve(static_cast<std::size_t>(total));
  wire.reserve(static_cast<std::size_t>(total));
  server.reserve(static_cast<std::size_t>(total));
  std::int64_t newest = -1;
  Clock::time_point last_result{};
  std::thread receiver([&] {
    std::vector<std::uint8_t> buf(kMaxPacketSize + 1);
    Message msg;
    while (!done.load()) {
      Endpoint from;
      Clock::time_point arrived;
      const long n = sock.receive(buf, from, 20, &arrived);
      if (n < 0) continue;
      const auto t = now_ns();
      if (decode(std::span(buf.data(), static_cast<std::size_t>(n)), msg) != DecodeError::ok) continue;
      if (const auto* r = std::get_if<Result>(&msg)) {
        if (opt.on_result) opt.on_result(*r);
        if (r->session != session || r->frame >= static_cast<std::uint64_t>(total)) {
          ++rep.unexpected;
          continue;
        }
        const auto f = static_cast<std::size_t>(r->frame);
        if (got[f]) {
          ++rep.duplicate_results;
          continue;
        }
        got[f] = 1;
        ++rep.results;
        if (r->flags & result_valid) ++rep.valid_results;
        if (r->flags & result_out_of_order) ++rep.out_of_order_flags;
        if (static_cast<std::int64_t>(r->frame) < newest) ++rep.late_results;
        newest = std::max(newest, static_cast<std::int64_t>(r->frame));
        e2e.push_back(to_u32_ns(static_cast<std::int64_t>(t - r->capture_time_ns)));
        if (const auto s0 = sent_at[f].load(std::memory_order_acquire))
          wire.push_back(to_u32_ns(static_cast<std::int64_t>(t - s0)));
        server.push_back(r->server_latency_ns);
        const auto arrived_ns = static_cast<std::uint64_t>(
            std::chrono::duration_cast<std::chrono::nanoseconds>(arrived.time_since_epoch()).count());
        wait.push_back(to_u32_ns(static_cast<std::int64_t>(t - std::min(t, arrived_ns))));
        if (opt.trace)
          rep.trace.push_back(ClientFrameTrace{r->frame, static_cast<std::int64_t>(r->capture_time_ns),
                                               static_cast<std::int64_t>(sent_at[f].load(std::memory_order_acquire)),
                                               static_cast<std::int64_t>(arrived_ns), static_cast<std::int64_t>(t),
                                               r->server_latency_ns});
        last_result = from_ns(t);
      } else if (std::get_if<LabelsRequest>(&msg)) {
        ++labels_requests;
        if (send_packet(labels_packet)) ++labels_sent;
      } else if (const auto* mi = std::get_if<ModelInfo>(&msg)) {
        rep.model_matched = mi->matched;
      } else if (const auto* st = std::get_if<Stats>(&msg)) {
        rep.server_stats = *st;
        got_stats = true;
      }
    }
  });

  auto stop_receiver = [&] {
    done = true;
    if (receiver.joinable()) receiver.join();
  };
  try {
    if (send_packet(labels_packet)) ++labels_sent;
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / opt.rate_hz));
    const auto labels_every = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(std::max(0.01, opt.labels_interval_s)));
    // Give the server a moment to learn the labels before the first frame.
    const auto start = Clock::now() + std::chrono::milliseconds(20);
    auto next_labels = start + labels_every;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Frame frame;
    frame.session = session;
    frame.encoding = opt.encoding;
    std::vector<std::uint8_t> packet, held;
    std::vector<std::uint32_t> lag;
    lag.reserve(static_cast<std::size_t>(total));
    Clock::time_point first_send{}, last_send{};
    for (std::int64_t i = 0; i < total; ++i) {
      const auto when = start + period * i;
      const std::size_t src = static_cast<std::size_t>(i % source.frames);
      frame.frame = static_cast<std::uint64_t>(i);
      frame.capture_time_ns = static_cast<std::uint64_t>(
          std::chrono::duration_cast<std::chrono::nanoseconds>(when.time_since_epoch()).count());
      frame.visible.assign(source.visible.begin() + static_cast<std::ptrdiff_t>(src * k),
                           source.visible.begin() + static_cast<std::ptrdiff_t>((src + 1) * k));
      frame.positions.assign(source.positions.begin() + static_cast<std::ptrdiff_t>(src * k * 3),
                             source.positions.begin() + static_cast<std::ptrdiff_t>((src + 1) * k * 3));
      encode(frame, packet);
      const bool drop = opt.loss > 0 && u(rng) < opt.loss;
      const bool swap = !drop && opt.reorder > 0 && held.empty() && i + 1 < total && u(rng) < opt.reorder;
      pace_until(when);
      const auto t = Clock::now();
      if (t >= next_labels) {
        if (send_packet(labels_packet)) ++labels_sent;
        next_labels = t + labels_every;
      }
      if (drop) {
        ++rep.not_sent_loss;
        continue;
      }
      auto send_frame = [&](const std::vector<std::uint8_t>& p, std::int64_t number) {
        sent_at[static_cast<std::size_t>(number)].store(now_ns(), std::memory_order_release);
        if (send_packet(p)) {
          ++rep.sent;
        } else {
          sent_at[static_cast<std::size_t>(number)].store(0, std::memory_order_relaxed);
          ++rep.send_errors;
        }
      };
      if (swap) {
        held = packet;
        ++rep.reordered;
        continue;
      }
      send_frame(packet, i);
      if (!held.empty()) {
        send_frame(held, i - 1);
        held.clear();
      }
      lag.push_back(to_u32_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(t - when).count()));
      if (first_send == Clock::time_point{}) first_send = t;
      last_send = t;
      if (opt.log && i > 0 && i % static_cast<std::int64_t>(std::max(1.0, opt.rate_hz)) == 0)
        *opt.log << fmt::format("stream-client: {} frames sent\n", i);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(opt.drain_s));
    std::vector<std::uint8_t> req;
    encode(StatsRequest{session}, req);
    send_packet(req);
    // The server answers in arrival order, so its STATS come after every
    // RESULT it will send: wait for them (a bounded time: it may be gone).
    const auto stats_deadline = Clock::now() + std::chrono::seconds(2);
    while (!got_stats.load() && Clock::now() < stats_deadline) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    stop_receiver();
    rep.labels_sent = labels_sent;
    rep.labels_requests = labels_requests;
    for (std::int64_t i = 0; i < total; ++i)
      if (sent_at[static_cast<std::size_t>(i)].load() && !got[static_cast<std::size_t>(i)]) ++rep.lost;
    const double send_span = std::chrono::duration<double>(last_send - first_send).count();
    rep.send_rate_hz = send_span > 0 && lag.size() > 1 ? static_cast<double>(lag.size() - 1) / send_span : 0.0;
    const double result_span = std::chrono::duration<double>(last_result - first_send).count();
    rep.results_per_s = result_span > 0 && rep.results > 1 ? static_cast<double>(rep.results - 1) / result_span : 0.0;
    rep.e2e = LatencySummary::of(std::move(e2e));
    rep.server = LatencySummary::of(std::move(server));
    rep.send_to_result = LatencySummary::of(std::move(wire));
    rep.send_lag = LatencySummary::of(std::move(lag));
    rep.receive_wait = LatencySummary::of(std::move(wait));
  } catch (...) {
    stop_receiver();
    throw;
  }
  return rep;
}

}  // namespace omc::stream
