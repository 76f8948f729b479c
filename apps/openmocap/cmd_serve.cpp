// openmocap serve: live solving over UDP (stream/server.hpp; the protocol is
// docs/FORMATS.md "## Live stream protocol").
#include <fmt/format.h>

#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/stream/realtime.hpp"
#include "openmocap/stream/server.hpp"

namespace omc::cli {


namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
}  // namespace

Runner register_serve(CLI::App& app) {
  auto* sub = app.add_subcommand("serve", "Solve marker frames received over UDP and send the results back");
  static stream::ServerOptions o;
  static std::string model, mode = "single", json_out, trace_out;
  sub->add_option("--bind", o.bind, "Local address host:port (port 0 = any free port)")->capture_default_str();
  sub->add_option("--reply-to", o.reply_to, "Send results to host:port instead of back to each sender");
  sub->add_option("--model", model, "Model folder (default: models/default of the repository)");
  sub->add_option("--mode", mode, "single: solve each frame on arrival; batch: solve the frames waiting together")
      ->check(CLI::IsMember({"single", "batch"}))
      ->capture_default_str();
  sub->add_option("--max-batch", o.max_batch, "Batch mode: most frames per solve")->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--threads", o.threads, "Batch mode: threads a batch is split across")->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--max-frames", o.max_frames, "Stop after this many solved frames (0 = no limit)");
  sub->add_option("--duration", o.duration_s, "Stop after this many seconds (0 = until SIGINT/SIGTERM)");
  sub->add_option("--idle-exit", o.idle_exit_s, "Stop when nothing came for this many seconds (0 = never)");
  sub->add_option("--stats-interval", o.stats_interval_s, "Seconds between stats lines on stderr (0 = none)")
      ->capture_default_str();
  sub->add_option("--min-visible", o.solve.min_visible, "Frames with fewer usable markers are not solved")
      ->capture_default_str();
  sub->add_option("--json", json_out, "Write the final summary as JSON");
  sub->add_option("--trace", trace_out, "Write per-frame stage times (ns, steady clock) as CSV");
  sub->add_option("--ws", o.ws_bind,
                  "Also broadcast results as JSON over WebSocket on host:port (for `view --live`; port 0 = any)");
  sub->add_option("--ws-rate", o.ws_max_rate, "Most WebSocket result messages per second (0 = every frame)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  static std::string mirror_rotation = "card";
  add_mirror_rotation_option(sub, mirror_rotation, " (off: the lowest latency)");
  static bool realtime = false;
  sub->add_flag("--realtime", realtime, "Run with SCHED_FIFO priority 10 (needs CAP_SYS_NICE)");
  return [] {
    namespace fs = std::filesystem;
    (void)stream::Endpoint::parse(o.bind);  // a typo fails before the model loads
    if (!o.ws_bind.empty()) (void)stream::Endpoint::parse(o.ws_bind);
    const fs::path dir = model.empty() ? default_model_dir() : fs::path(model);
    if (!fs::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "serve: no solver model here (model.json + model.npz); pass --model");
    const SolverModel m = SolverModel::load(dir);
    o.solve.mirror_rotation = parse_mirror_rotation(mirror_rotation);
    if (m.mirrors_rotation(o.solve) && !m.can_mirror())
      throw Error::in_file(dir.string(), "serve: --mirror-rotation on needs a model with a complete left/right map");
    o.mode = mode == "batch" ? stream::SolveMode::batch : stream::SolveMode::single;
    o.log = &std::cerr;
    o.trace = !trace_out.empty();
    o.stop = &g_stop;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    if (realtime) stream::make_realtime("serve", stream::kServerRealtimePriority, std::cerr);
    stream::StreamServer server(m, o);
    std::cerr << fmt::format("serve: listening on {} ({} markers, {} joints, mode {}, rotation mirror pass {}), "
                             "model {}\n",
                             server.local().to_string(), m.num_markers(), m.num_joints(), mode,
                             m.mirrors_rotation(o.solve) ? "on" : "off", dir.string());
    if (!o.ws_bind.empty())
      std::cerr << fmt::format("serve: websocket on ws://{}/ (at most {} results/s)\n", server.ws_local().to_string(),
                               o.ws_max_rate);
    std::cerr << std::flush;
    server.run();
    const stream::ServerSummary s = server.summary();
    std::cerr << server.stats_line() << "\n";
    std::cout << s.to_text();
    if (!json_out.empty()) save_json(json_out, s.to_json());
    if (!trace_out.empty()) {
      std::ofstream f(trace_out);
      stream::StreamServer::write_trace(f, server.traces());
      if (!f) throw Error::in_file(trace_out, "serve: cannot write the trace");
    }
    return 0;
  };
}

}  // namespace omc::cli
