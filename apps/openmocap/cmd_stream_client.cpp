// openmocap stream-client: load generator and client for `serve`
// (stream/client.hpp): paced FRAMEs from a take or synthetic, latency report.
#include <fmt/format.h>

#include <fstream>
#include <iostream>

#include "commands.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/solver/take_solve.hpp"
#include "openmocap/stream/client.hpp"
#include "openmocap/stream/realtime.hpp"
#include "openmocap/stream/udp.hpp"

namespace omc::cli {


Runner register_stream_client(CLI::App& app) {
  auto* sub = app.add_subcommand("stream-client", "Send marker frames to `serve` at a fixed rate; report latency");
  static stream::ClientOptions o;
  static std::string take, model, json_out, trace_out, encoding = "visible";
  static double occlusion = 0.1;
  static bool verbose = false;
  sub->add_option("--target", o.target, "Server address host:port")->capture_default_str();
  sub->add_option("--bind", o.bind, "Local address host:port")->capture_default_str();
  sub->add_option("--rate", o.rate_hz, "Frames per second")->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_option("--duration", o.duration_s, "Seconds of frames to send")->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--frames", o.max_frames, "Frames to send (overrides --duration)");
  sub->add_option("--take", take, "Take to loop (.npz markers/shard or .c3d); default: synthetic frames");
  sub->add_option("--model", model, "Model folder whose marker layout is sent (default: models/default)");
  sub->add_option("--occlusion", occlusion, "Synthetic frames: probability a marker is hidden")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub->add_option("--loss", o.loss, "Probability a frame is withheld (simulated loss)")->check(CLI::Range(0.0, 1.0));
  sub->add_option("--reorder", o.reorder, "Probability a frame is sent after its successor")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--encoding", encoding, "visible: positions of visible markers only; all: every marker")
      ->check(CLI::IsMember({"visible", "all"}))->capture_default_str();
  sub->add_option("--label-prefix", o.label_prefix, "Prefix for every label, e.g. 'Subject:'");
  sub->add_option("--session", o.session, "Session id (0 = random)");
  sub->add_option("--drain", o.drain_s, "Seconds to wait for results after the last frame")->capture_default_str();
  sub->add_option("--seed", o.seed, "Seed of --loss/--reorder/synthetic occlusion")->capture_default_str();
  sub->add_option("--json", json_out, "Write the figures as JSON");
  sub->add_option("--trace", trace_out, "Write per-result stage times (ns, steady clock) as CSV");
  sub->add_flag("--verbose", verbose, "Progress lines on stderr");
  static bool realtime = false;
  sub->add_flag("--realtime", realtime, "Run with SCHED_FIFO priority 11, one above serve --realtime (needs CAP_SYS_NICE)");
  return [] {
    namespace fs = std::filesystem;
    (void)stream::Endpoint::parse(o.target);  // a typo fails before the model loads
    const fs::path dir = model.empty() ? default_model_dir() : fs::path(model);
    if (!fs::exists(model_card_path(dir)))
      throw Error::in_file(dir.string(), "stream-client: no solver model here (model.json + model.npz); pass --model");
    // The layout only: the card has names and rest markers, no weights needed.
    const SolverConfig config = ModelCard::from_json(load_json(model_card_path(dir)), model_card_path(dir).string()).config;
    o.encoding = encoding == "all" ? stream::PositionEncoding::all_markers : stream::PositionEncoding::visible_only;
    if (verbose) o.log = &std::cerr;
    o.trace = !trace_out.empty();
    const stream::FrameSource src =
        take.empty() ? stream::FrameSource::synthetic(config, 2400, o.rate_hz, occlusion, o.seed)
                     : stream::FrameSource::from_take(take, config);
    if (realtime) stream::make_realtime("stream-client", stream::kClientRealtimePriority, std::cerr);
    const stream::ClientReport r = stream::run_client(src, o);
    std::cout << r.to_text();
    if (!json_out.empty()) {
      Json j = r.to_json();
      j["rate_hz"] = o.rate_hz;
      j["target"] = o.target;
      j["source"] = take.empty() ? std::string("synthetic") : take;
      save_json(json_out, j);
    }
    if (!trace_out.empty()) {
      std::ofstream f(trace_out);
      r.write_trace(f);
      if (!f) throw Error::in_file(trace_out, "stream-client: cannot write the trace");
    }
    return 0;
  };
}

}  // namespace omc::cli
