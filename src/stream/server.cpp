#include "openmocap/stream/server.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <ostream>

#include "openmocap/core/error.hpp"

namespace omc::stream {

namespace {
std::uint32_t ns_between(StreamServer::Clock::time_point a, StreamServer::Clock::time_point b) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(b - a).count();
  return static_cast<std::uint32_t>(std::clamp<std::int64_t>(ns, 0, 0xFFFFFFFFll));
}

std::int64_t steady_ns(StreamServer::Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}
}  // namespace

LatencySummary LatencySummary::of(std::vector<std::uint32_t> ns) {
  LatencySummary s;
  s.count = static_cast<std::int64_t>(ns.size());
  if (ns.empty()) return s;
  std::sort(ns.begin(), ns.end());
  auto rank = [&](double q) {
    const auto i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(ns.size())));
    return ns[std::min(ns.size() - 1, i == 0 ? 0 : i - 1)] * 1e-6;
  };
  s.p50_ms = rank(0.50);
  s.p90_ms = rank(0.90);
  s.p99_ms = rank(0.99);
  s.max_ms = ns.back() * 1e-6;
  s.mean_ms = std::accumulate(ns.begin(), ns.end(), 0.0) * 1e-6 / static_cast<double>(ns.size());
  return s;
}

Json LatencySummary::to_json() const {
  return Json{{"count", count}, {"p50_ms", p50_ms}, {"p90_ms", p90_ms}, {"p99_ms", p99_ms},
              {"max_ms", max_ms}, {"mean_ms", mean_ms}};
}

Json ServerSummary::to_json() const {
  Json c = Json::object();
  for (int i = 0; i < stat_count; ++i) c[std::string(stat_name(i))] = counters[i];
  Json m = Json::object();
  for (int i = 1; i < kDecodeErrorCount; ++i)
    if (malformed_by_kind[i]) m[std::string(to_string(static_cast<DecodeError>(i)))] = malformed_by_kind[i];
  Json j{{"counters", c},          {"malformed_by_kind", m}, {"latency", latency.to_json()},
         {"queue", queue.to_json()},  {"solve", solve.to_json()}, {"seconds", seconds},
         {"frames_per_s", frames_per_s}, {"mean_batch", mean_batch}};
  if (has_ws) {
    j["websocket"] = Json{{"accepted", ws.ws.accepted},   {"handshakes", ws.ws.handshakes}, {"rejected", ws.ws.rejected},
                          {"closed", ws.ws.closed},       {"messages", ws.ws.messages},     {"sent", ws.ws.sent},
                          {"dropped", ws.ws.dropped},     {"pings", ws.ws.pings},           {"results", ws.results},
                          {"throttled", ws.throttled},
                          {"unwatched", ws.unwatched}};
  }
  return j;
}

std::string ServerSummary::to_text() const {
  std::string s = "serve summary:\n";
  for (int i = 0; i < stat_count; ++i) s += fmt::format("  {:<16} {}\n", stat_name(i), counters[i]);
  for (int i = 1; i < kDecodeErrorCount; ++i)
    if (malformed_by_kind[i])
      s += fmt::format("    malformed: {:<48} {}\n", to_string(static_cast<DecodeError>(i)), malformed_by_kind[i]);
  s += fmt::format("  solved {:.1f} frames/s over {:.2f} s, mean batch {:.2f}\n", frames_per_s, seconds, mean_batch);
  s += fmt::format("  latency receive->sent ms: p50 {:.3f} p90 {:.3f} p99 {:.3f} max {:.3f} (n={})\n", latency.p50_ms,
                   latency.p90_ms, latency.p99_ms, latency.max_ms, latency.count);
  s += fmt::format("  queue ms (kernel arrival->receive): p50 {:.3f} p99 {:.3f} max {:.3f}\n", queue.p50_ms,
                   queue.p99_ms, queue.max_ms);
  s += fmt::format("  solve ms/frame: p50 {:.3f} p99 {:.3f} max {:.3f}\n", solve.p50_ms, solve.p99_ms, solve.max_ms);
  if (has_ws)
    s += fmt::format(
        "  websocket: {} clients upgraded ({} rejected, {} closed), {} results broadcast, {} throttled, {} with no client, "
        "{} dropped for slow clients\n",
        ws.ws.handshakes, ws.ws.rejected, ws.ws.closed, ws.results, ws.throttled, ws.unwatched, ws.ws.dropped);
  return s;
}

StreamServer::StreamServer(const SolverModel& model, ServerOptions options)
    : model_(model), options_(std::move(options)), socket_(Endpoint::parse(options_.bind)) {
  if (!options_.reply_to.empty()) {
    reply_to_ = Endpoint::parse(options_.reply_to);
    has_reply_to_ = true;
  }
  options_.max_batch = std::max(1, options_.max_batch);
  options_.threads = std::max(1, options_.threads);
  workspaces_.resize(static_cast<std::size_t>(options_.threads));
  const int j = model_.num_joints(), k = model_.num_markers();
  result_.joints.resize(static_cast<std::size_t>(j) * 3);
  result_.rotations.resize(static_cast<std::size_t>(j) * 4);
  result_.markers.resize(static_cast<std::size_t>(k) * 3);
  if (!options_.ws_bind.empty()) {
    ws_ = std::make_unique<WebSocketServer>(Endpoint::parse(options_.ws_bind));
    const SolverConfig& c = model_.config();
    ws_->set_hello(Json{{"type", "hello"},
                        {"joint_names", c.joint_names},
                        {"parents", c.parents},
                        {"marker_names", c.marker_names},
                        {"fps", options_.ws_max_rate}}
                       .dump());
  }
}

Endpoint StreamServer::ws_local() const {
  if (!ws_) throw Error("serve: no WebSocket (ServerOptions::ws_bind is empty)");
  return ws_->local();
}

void StreamServer::broadcast_ws(const Pending& p, const SolverModel::Output& out) {
  const auto now = Clock::now();
  if (ws_any_ && options_.ws_max_rate > 0 &&
      std::chrono::duration<double>(now - ws_last_).count() < 1.0 / options_.ws_max_rate) {
    ++ws_counters_.throttled;
    return;
  }
  if (ws_->clients() == 0) {
    ++ws_counters_.unwatched;
    return;
  }
  ws_any_ = true;
  ws_last_ = now;
  const int k = model_.num_markers();
  Json joints = Json::array(), rotations = Json::array(), markers = Json::array(), input = Json::array();
  for (std::size_t i = 0; i < out.joints.size(); ++i) {
    const Vec3& v = out.joints[i];
    const Quat& q = out.joint_rotations[i];
    joints.push_back({v.x(), v.y(), v.z()});
    rotations.push_back({q.w(), q.x(), q.y(), q.z()});
  }
  for (const Vec3& v : out.markers) markers.push_back({v.x(), v.y(), v.z()});
  for (int i = 0; i < k; ++i) {
    const std::size_t at = p.slot * static_cast<std::size_t>(k) + static_cast<std::size_t>(i);
    const Vec3f& v = pending_markers_[at];
    if (pending_visible_[at] && std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()))
      input.push_back({v.x(), v.y(), v.z()});
    else
      input.push_back(nullptr);
  }
  const Json msg{{"type", "result"}, {"frame", p.frame},   {"session", p.session}, {"valid", out.valid},
                 {"joints", joints}, {"rotations", rotations}, {"markers", markers}, {"input", input}};
  ws_->broadcast(msg.dump());
  ++ws_counters_.results;
}

StreamServer::Session& StreamServer::session(std::uint32_t id) {
  auto it = sessions_.find(id);
  if (it == sessions_.end()) {
    if (sessions_.size() >= kMaxSessions) {
      auto oldest = sessions_.begin();
      for (auto j = sessions_.begin(); j != sessions_.end(); ++j)
        if (j->second.last_active < oldest->second.last_active) oldest = j;
      if (options_.log) *options_.log << fmt::format("serve: session table full, forgetting session {:08x}\n", oldest->first);
      sessions_.erase(oldest);
    }
    it = sessions_.emplace(id, Session{}).first;
    it->second.seen_bits.assign(kSeenWindow / 64, 0);
  }
  return it->second;
}

bool StreamServer::seen(Session& s, std::uint64_t f) {
  auto bit = [&](std::uint64_t n) -> std::uint64_t& { return s.seen_bits[(n % kSeenWindow) / 64]; };
  auto mask = [](std::uint64_t n) { return std::uint64_t{1} << (n % 64); };
  if (!s.any_received || f > s.highest_received) {
    // Forget the numbers that leave the window.
    if (!s.any_received || f - s.highest_received >= kSeenWindow) {
      std::fill(s.seen_bits.begin(), s.seen_bits.end(), 0);
    } else {
      for (std::uint64_t n = s.highest_received + 1; n <= f; ++n) bit(n) &= ~mask(n);
    }
    s.any_received = true;
    s.highest_received = f;
    bit(f) |= mask(f);
    return false;
  }
  // Too old to remember: report it as late, not as a duplicate.
  if (s.highest_received - f >= kSeenWindow) return false;
  const bool was = (bit(f) & mask(f)) != 0;
  bit(f) |= mask(f);
  return was;
}

void StreamServer::send(const std::vector<std::uint8_t>& packet, const Endpoint& to) {
  if (!socket_.send_to(packet, to)) ++counters_[stat_send_errors];
}

const Endpoint& StreamServer::reply_endpoint(const Session& s) const { return has_reply_to_ ? reply_to_ : s.peer; }

void StreamServer::ingest(std::span<const std::uint8_t> datagram, const Endpoint& from, Clock::time_point received,
                          Clock::time_point arrived) {
  if (arrived == Clock::time_point{} || arrived > received) arrived = received;
  ++counters_[stat_received];
  Message msg;
  const DecodeError err = decode(datagram, msg);
  if (err != DecodeError::ok) {
    ++counters_[stat_malformed];
    ++malformed_[static_cast<int>(err)];
    return;
  }
  if (const auto* m = std::get_if<Frame>(&msg)) {
    on_frame(*m, from, received, arrived);
  } else if (const auto* l = std::get_if<Labels>(&msg)) {
    ++counters_[stat_control];
    on_labels(*l, from);
  } else if (const auto* r = std::get_if<StatsRequest>(&msg)) {
    ++counters_[stat_control];
    Session& s = session(r->session);
    s.peer = from;
    const ServerSummary sum = summary();
    Stats st;
    st.session = r->session;
    st.counters = counters_;
    st.latency_p50_ns = static_cast<std::uint32_t>(sum.latency.p50_ms * 1e6);
    st.latency_p99_ns = static_cast<std::uint32_t>(sum.latency.p99_ms * 1e6);
    st.latency_max_ns = static_cast<std::uint32_t>(sum.latency.max_ms * 1e6);
    encode(st, packet_);
    send(packet_, reply_endpoint(s));
  } else {
    ++counters_[stat_ignored];
  }
}

void StreamServer::on_labels(const Labels& m, const Endpoint& from) {
  Session& s = session(m.session);
  s.peer = from;
  s.last_active = StreamServer::Clock::now();
  if (!s.has_labels || s.labels != m.labels) {
    const LabelMap map = map_labels(m.labels, model_.config().marker_names);
    s.labels = m.labels;
    s.input_of_model = map.input_of_model;
    s.matched = map.matched();
    s.has_labels = true;
    if (options_.log)
      *options_.log << fmt::format("serve: session {:08x} from {}: {} labels, {} of {} model markers matched{}{}\n",
                                   m.session, from.to_string(), m.labels.size(), s.matched, model_.num_markers(),
                                   map.extra.empty() ? "" : ", extra: ", fmt::join(map.extra, " "));
  }
  ModelInfo info;
  info.session = m.session;
  info.matched = static_cast<std::uint16_t>(s.matched);
  info.joint_names = model_.config().joint_names;
  for (int p : model_.config().parents) info.parents.push_back(static_cast<std::int16_t>(p));
  info.marker_names = model_.config().marker_names;
  encode(info, packet_);
  send(packet_, reply_endpoint(s));
}

void StreamServer::on_frame(const Frame& m, const Endpoint& from, Clock::time_point received,
                            Clock::time_point arrived) {
  Session& s = session(m.session);
  s.peer = from;
  s.last_active = received;
  if (!s.has_labels) {
    ++counters_[stat_no_labels];
    // One request per 50 ms is enough for the client to answer.
    if (received - s.last_labels_request > std::chrono::milliseconds(50)) {
      s.last_labels_request = received;
      encode(LabelsRequest{m.session}, packet_);
      send(packet_, reply_endpoint(s));
    }
    return;
  }
  if (m.visible.size() != s.labels.size()) {
    ++counters_[stat_layout_mismatch];
    return;
  }
  const bool newer_seen = s.any_received && m.frame < s.highest_received;
  if (seen(s, m.frame)) {
    ++counters_[stat_duplicate];
    return;
  }
  if (s.any_solved && m.frame <= s.newest_solved) {
    ++counters_[stat_late];
    return;
  }
  const int k = model_.num_markers();
  const std::size_t slot = pending_.size();
  pending_markers_.resize((slot + 1) * static_cast<std::size_t>(k));
  pending_visible_.resize((slot + 1) * static_cast<std::size_t>(k));
  for (int i = 0; i < k; ++i) {
    const int in = s.input_of_model[i];
    Vec3f& p = pending_markers_[slot * k + i];
    std::uint8_t& v = pending_visible_[slot * k + i];
    if (in >= 0 && m.visible[in]) {
      p = Vec3f(m.positions[in * 3], m.positions[in * 3 + 1], m.positions[in * 3 + 2]);
      v = 1;
    } else {
      p.setZero();
      v = 0;
    }
  }
  pending_.push_back(
      Pending{m.session, m.frame, m.capture_time_ns, received, arrived, newer_seen, reply_endpoint(s), slot});
}

void StreamServer::send_result(const Pending& p, const SolverModel::Output& out, std::uint32_t solve_ns,
                               Clock::time_point solve_start, Clock::time_point solve_end) {
  Result& r = result_;
  r.session = p.session;
  r.frame = p.frame;
  r.capture_time_ns = p.capture_time_ns;
  r.solve_ns = solve_ns;
  r.flags = static_cast<std::uint16_t>((out.valid ? result_valid : 0) | (p.out_of_order ? result_out_of_order : 0));
  r.num_visible = static_cast<std::uint16_t>(out.num_visible);
  const int j = model_.num_joints(), k = model_.num_markers();
  for (int i = 0; i < j; ++i) {
    for (int c = 0; c < 3; ++c) r.joints[i * 3 + c] = static_cast<float>(out.joints[i][c]);
    const Quat& q = out.joint_rotations[i];
    r.rotations[i * 4 + 0] = static_cast<float>(q.w());
    r.rotations[i * 4 + 1] = static_cast<float>(q.x());
    r.rotations[i * 4 + 2] = static_cast<float>(q.y());
    r.rotations[i * 4 + 3] = static_cast<float>(q.z());
  }
  for (int i = 0; i < k; ++i)
    for (int c = 0; c < 3; ++c) r.markers[i * 3 + c] = static_cast<float>(out.markers[i][c]);
  r.server_latency_ns = ns_between(p.received, Clock::now());
  encode(r, packet_);
  send(packet_, p.reply);
  const auto sent = Clock::now();
  ++counters_[stat_results_sent];
  latency_ns_.push_back(ns_between(p.received, sent));
  queue_ns_.push_back(ns_between(p.arrived, p.received));
  if (options_.trace)
    traces_.push_back(FrameTrace{p.session, p.frame, p.capture_time_ns, steady_ns(p.arrived), steady_ns(p.received),
                                 steady_ns(solve_start), steady_ns(solve_end), steady_ns(sent)});
  // After the UDP result and its latency: the browser never delays it.
  if (ws_) broadcast_ws(p, out);
}

int StreamServer::solve_pending() {
  if (pending_.empty()) return 0;
  const int k = model_.num_markers();
  // Frame order within a session: an earlier frame that arrived later is
  // still solved (flagged out of order) instead of being called late.
  std::stable_sort(pending_.begin(), pending_.end(), [](const Pending& a, const Pending& b) {
    return a.session != b.session ? a.session < b.session : a.frame < b.frame;
  });
  const int n = static_cast<int>(pending_.size());
  batch_markers_.resize(static_cast<std::size_t>(n) * k);
  batch_visible_.resize(static_cast<std::size_t>(n) * k);
  for (int f = 0; f < n; ++f) {
    std::copy_n(&pending_markers_[pending_[f].slot * k], k, &batch_markers_[static_cast<std::size_t>(f) * k]);
    std::copy_n(&pending_visible_[pending_[f].slot * k], k, &batch_visible_[static_cast<std::size_t>(f) * k]);
  }
  outputs_.resize(n);
  const auto t0 = Clock::now();
  if (n == 1) {
    model_.solve(batch_markers_.data(), batch_visible_.data(), outputs_[0], workspaces_[0], options_.solve);
  } else {
    const int chunks = std::min(options_.threads, n);
    auto solve_chunk = [&](int c) {
      const int b = n * c / chunks, e = n * (c + 1) / chunks;
      std::vector<SolverModel::Output> part;
      model_.solve_batch(&batch_markers_[static_cast<std::size_t>(b) * k],
                         &batch_visible_[static_cast<std::size_t>(b) * k], e - b, part, workspaces_[c],
                         options_.solve);
      std::move(part.begin(), part.end(), outputs_.begin() + b);
    };
    if (chunks == 1) {
      solve_chunk(0);
    } else {
      tbb::task_arena arena(chunks);
      arena.execute([&] { tbb::parallel_for(0, chunks, solve_chunk); });
    }
  }
  const auto t1 = Clock::now();
  const std::uint32_t per_frame = ns_between(t0, t1) / static_cast<std::uint32_t>(n);
  ++solve_calls_;
  for (int f = 0; f < n; ++f) {
    const Pending& p = pending_[f];
    Session& s = session(p.session);  // (re-created if evicted meanwhile: then only its history is lost)
    if (s.any_solved && p.frame > s.newest_solved + 1) counters_[stat_skipped] += p.frame - s.newest_solved - 1;
    s.any_solved = true;
    s.newest_solved = p.frame;
    ++counters_[stat_solved];
    if (!outputs_[f].valid) ++counters_[stat_invalid];
    if (p.out_of_order) ++counters_[stat_out_of_order];
    solve_ns_.push_back(per_frame);
    send_result(p, outputs_[f], per_frame, t0, t1);
  }
  const auto now = Clock::now();
  if (!any_solved_) first_solved_ = now;
  any_solved_ = true;
  last_solved_ = now;
  pending_.clear();
  return n;
}

ServerSummary StreamServer::summary() const {
  ServerSummary s;
  s.counters = counters_;
  s.malformed_by_kind = malformed_;
  s.latency = LatencySummary::of(latency_ns_);
  s.queue = LatencySummary::of(queue_ns_);
  s.solve = LatencySummary::of(solve_ns_);
  s.seconds = any_solved_ ? std::chrono::duration<double>(last_solved_ - first_solved_).count() : 0.0;
  const auto solved = counters_[stat_solved];
  s.frames_per_s = s.seconds > 0 && solved > 1 ? static_cast<double>(solved - 1) / s.seconds : 0.0;
  s.mean_batch = solve_calls_ ? static_cast<double>(solved) / static_cast<double>(solve_calls_) : 0.0;
  if (ws_) {
    s.has_ws = true;
    s.ws = ws_counters_;
    s.ws.ws = ws_->stats();
  }
  return s;
}

std::string StreamServer::stats_line() const {
  const auto& c = counters_;
  return fmt::format(
      "serve: received {} solved {} invalid {} out_of_order {} late {} duplicate {} skipped {} malformed {} "
      "no_labels {} layout_mismatch {} ignored {} send_errors {}",
      c[stat_received], c[stat_solved], c[stat_invalid], c[stat_out_of_order], c[stat_late], c[stat_duplicate],
      c[stat_skipped], c[stat_malformed], c[stat_no_labels], c[stat_layout_mismatch], c[stat_ignored],
      c[stat_send_errors]);
}

void StreamServer::write_trace(std::ostream& out, const std::vector<FrameTrace>& traces) {
  out << "session,frame,capture_ns,arrived_ns,received_ns,solve_start_ns,solve_end_ns,sent_ns\n";
  for (const FrameTrace& t : traces)
    out << fmt::format("{},{},{},{},{},{},{},{}\n", t.session, t.frame, t.capture_ns, t.arrived_ns, t.received_ns,
                       t.solve_start_ns, t.solve_end_ns, t.sent_ns);
}

void StreamServer::run() {
  std::vector<std::uint8_t> buf(kMaxPacketSize + 1);
  const auto start = Clock::now();
  auto next_stats = start + std::chrono::duration_cast<Clock::duration>(
                                std::chrono::duration<double>(std::max(0.05, options_.stats_interval_s)));
  Clock::time_point last_datagram{};
  bool any_datagram = false;
  std::uint64_t solved_at_last_line = 0, received_at_last_line = 0;
  auto last_line = start;
  for (;;) {
    const auto now = Clock::now();
    if (options_.stop && options_.stop->load()) break;
    if (options_.max_frames > 0 && counters_[stat_solved] >= static_cast<std::uint64_t>(options_.max_frames)) break;
    if (options_.duration_s > 0 && now - start >= std::chrono::duration<double>(options_.duration_s)) break;
    if (options_.idle_exit_s > 0 && any_datagram &&
        now - last_datagram >= std::chrono::duration<double>(options_.idle_exit_s))
      break;
    if (options_.log && options_.stats_interval_s > 0 && now >= next_stats &&
        counters_[stat_received] != received_at_last_line) {
      received_at_last_line = counters_[stat_received];
      const double dt = std::chrono::duration<double>(now - last_line).count();
      *options_.log << stats_line()
                    << fmt::format(" | {:.1f} frames/s\n", (counters_[stat_solved] - solved_at_last_line) / dt);
      solved_at_last_line = counters_[stat_solved];
      last_line = now;
      next_stats = now + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(options_.stats_interval_s));
    }
    if (ws_) ws_->poll();
    Endpoint from;
    // 50 ms: how quickly a stop request or a deadline is noticed (and, with
    // --ws, the longest a browser's handshake waits while no frames come).
    Clock::time_point arrived;
    const long n = socket_.receive(buf, from, ws_ ? 20 : 50, &arrived);
    if (n < 0) continue;
    last_datagram = Clock::now();
    any_datagram = true;
    ingest(std::span(buf.data(), static_cast<std::size_t>(n)), from, last_datagram, arrived);
    if (options_.mode == SolveMode::batch) {
      // Take whatever else is already waiting, then solve it all at once.
      while (pending_.size() < static_cast<std::size_t>(options_.max_batch)) {
        const long m = socket_.receive(buf, from, 0, &arrived);
        if (m < 0) break;
        ingest(std::span(buf.data(), static_cast<std::size_t>(m)), from, Clock::now(), arrived);
      }
    }
    solve_pending();
  }
  // Frames already accepted are answered, not dropped.
  solve_pending();
}

}  // namespace omc::stream
