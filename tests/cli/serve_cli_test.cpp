// openmocap serve + stream-client as subprocesses on loopback: the client's
// figures and the server's summary agree frame for frame, and bad options
// give one clear error.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "openmocap/core/file.hpp"
#include "openmocap/core/npz.hpp"
#include "test_data.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string quote(const fs::path& p) { return "'" + p.string() + "'"; }

// serve on an ephemeral port in the background (it ends itself after 1.5 s
// without datagrams), the client at `client_args`, then both JSON reports.
test::CommandResult serve_and_stream(const fs::path& dir, const std::string& serve_args,
                                     const std::string& client_args) {
  const std::string cli = quote(test::cli_path());
  const std::string script =
      cli + " serve --bind 127.0.0.1:0 --idle-exit 1.5 --duration 20 --json " + quote(dir / "serve.json") + " " +
      serve_args + " > " + quote(dir / "serve.out") + " 2> " + quote(dir / "serve.err") +
      " & pid=$!\n"
      "for i in $(seq 100); do grep -q listening " + quote(dir / "serve.err") +
      " && break; sleep 0.1; done\n"
      "port=$(grep -o 'listening on 127.0.0.1:[0-9]*' " + quote(dir / "serve.err") +
      " | cut -d: -f2)\n"
      "[ -n \"$port\" ] || { cat " + quote(dir / "serve.err") + "; kill $pid; exit 3; }\n" + cli +
      " stream-client --target 127.0.0.1:$port --json " + quote(dir / "client.json") + " " + client_args +
      "\nrc=$?\nwait $pid\nsrc=$?\ncat " + quote(dir / "serve.out") + "\nexit $((rc + src))\n";
  write_file_atomic(dir / "run.sh", script);
  return test::run_command("bash " + quote(dir / "run.sh"));
}

TEST(CliServe, ClientAndServerAccountForEveryFrame) {
  auto dir = test::temp_dir("cli_serve");
  auto r = serve_and_stream(dir, "--mode batch", "--rate 240 --duration 1 --reorder 0.05 --label-prefix Sub:");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("serve summary"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("end-to-end latency"), std::string::npos) << r.output;
  const json c = json::parse(read_file(dir / "client.json"));
  const json s = json::parse(read_file(dir / "serve.json"));
  EXPECT_EQ(c["frames"], 240);
  EXPECT_EQ(c["sent"], 240);
  EXPECT_EQ(c["model_matched"], 41);
  const auto& sc = s["counters"];
  EXPECT_EQ(sc["solved"].get<int>() + sc["late"].get<int>(), 240);
  EXPECT_EQ(c["results"], sc["solved"]);
  EXPECT_EQ(c["lost"], sc["late"]);
  EXPECT_EQ(sc["malformed"], 0);
  EXPECT_EQ(sc["duplicate"], 0);
  EXPECT_GT(c["e2e_latency"]["p50_ms"].get<double>(), 0.0);
  EXPECT_GE(c["e2e_latency"]["p99_ms"].get<double>(), c["e2e_latency"]["p50_ms"].get<double>());
  EXPECT_EQ(s["latency"]["count"], sc["solved"]);
}

// A 40-frame marker npz (M1, marker_names with a subject prefix, fps) of the
// default model's rest markers drifting upwards, marker 3 always hidden.
fs::path write_take(const fs::path& dir) {
  const json card = json::parse(read_file(test::source_dir() / "models" / "default" / "model.json"));
  const auto names = card["architecture"]["marker_names"].get<std::vector<std::string>>();
  const auto rest = card["architecture"]["rest_markers"];
  const std::size_t F = 40, K = names.size();
  std::vector<float> m1(F * K * 3, 0.0f);
  for (std::size_t f = 0; f < F; ++f)
    for (std::size_t k = 0; k < K; ++k)
      if (k != 3)
        for (int c = 0; c < 3; ++c)
          m1[(f * K + k) * 3 + c] = rest[k][c].get<float>() + (c == 2 ? 1.0f + 0.002f * f : 0.0f);
  std::vector<std::string> prefixed;
  for (const auto& n : names) prefixed.push_back("Daniel:" + n);
  NpzArchive z;
  z["M1"] = NpyArray::from_floats({F, K, 3}, m1.data());
  z["marker_names"] = NpyArray::from_strings({K}, prefixed);
  z["fps"] = NpyArray::scalar(120.0f);
  const fs::path path = dir / "take.npz";
  write_npz(path, z);
  return path;
}

TEST(CliServe, LoopsATakeFile) {
  auto dir = test::temp_dir("cli_serve_take");
  const fs::path take = write_take(dir);
  auto r = serve_and_stream(dir, "--max-frames 100", "--rate 300 --frames 100 --encoding all --take " + quote(take));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json c = json::parse(read_file(dir / "client.json"));
  const json s = json::parse(read_file(dir / "serve.json"));
  EXPECT_EQ(c["sent"], 100);
  EXPECT_EQ(c["results"], 100);
  EXPECT_EQ(c["valid_results"], 100);
  EXPECT_EQ(c["lost"], 0);
  EXPECT_EQ(s["counters"]["solved"], 100);
  EXPECT_EQ(c["source"], take.string());
}

// --mirror-rotation: the server says which rotation pass it runs, and solves
// with either; a bad value is refused.
TEST(CliServe, RotationMirrorPassIsAnOption) {
  const json card = json::parse(read_file(test::source_dir() / "models" / "default" / "model.json"));
  const bool card_on = card.value("mirror_rotation", false);
  for (const std::string value : {"off", "on", "card"}) {
    auto dir = test::temp_dir("cli_serve_mirror_" + value);
    auto r = serve_and_stream(dir, "--max-frames 30 --mirror-rotation " + value, "--rate 200 --frames 30");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const bool on = value == "on" || (value == "card" && card_on);
    EXPECT_NE(read_file(dir / "serve.err").find(std::string("rotation mirror pass ") + (on ? "on" : "off")),
              std::string::npos)
        << value << ": " << read_file(dir / "serve.err");
    EXPECT_EQ(json::parse(read_file(dir / "client.json"))["results"], 30) << value;
  }
  auto r = test::run_command(quote(test::cli_path()) + " serve --bind 127.0.0.1:0 --mirror-rotation sideways");
  EXPECT_NE(r.exit_code, 0) << r.output;
}

TEST(CliServe, TraceFilesHaveOneLinePerResult) {
  auto dir = test::temp_dir("cli_serve_trace");
  auto r = serve_and_stream(dir, "--trace " + quote(dir / "serve.csv"),
                            "--rate 200 --frames 50 --drain 0.3 --trace " + quote(dir / "client.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json c = json::parse(read_file(dir / "client.json"));
  ASSERT_EQ(c["results"], 50);
  EXPECT_EQ(c["receive_wait"]["count"], 50);
  const json s = json::parse(read_file(dir / "serve.json"));
  EXPECT_EQ(s["queue"]["count"], 50);
  auto lines = [](const std::string& text) { return std::count(text.begin(), text.end(), '\n'); };
  const std::string sc = read_file(dir / "serve.csv"), cc = read_file(dir / "client.csv");
  EXPECT_EQ(lines(sc), 51) << sc.substr(0, 200);
  EXPECT_EQ(lines(cc), 51) << cc.substr(0, 200);
  EXPECT_EQ(sc.rfind("session,frame,", 0), 0u);
  EXPECT_EQ(cc.rfind("frame,scheduled_ns,", 0), 0u);
}

TEST(CliServe, BadAddressIsOneClearError) {
  auto r = test::run_command(quote(test::cli_path()) + " stream-client --target nonsense --duration 0.1");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("expected host:port"), std::string::npos) << r.output;
  r = test::run_command(quote(test::cli_path()) + " serve --bind 127.0.0.1:99999");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("port"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace omc

namespace omc {
namespace {

TEST(CliServe, SigtermAndSigintStopWithTheSummary) {
  for (const char* sig : {"INT", "TERM"}) {
    auto dir = test::temp_dir("cli_serve_sig");
    const std::string script = quote(test::cli_path()) + " serve --bind 127.0.0.1:0 > " + quote(dir / "out") +
                               " 2> " + quote(dir / "err") + " & pid=$!\n" +
                               "for i in $(seq 100); do grep -q listening " + quote(dir / "err") +
                               " && break; sleep 0.1; done\nkill -" + sig + " $pid\nwait $pid\nrc=$?\ncat " +
                               quote(dir / "out") + "\nexit $rc\n";
    write_file_atomic(dir / "run.sh", script);
    auto r = test::run_command("bash " + quote(dir / "run.sh"));
    EXPECT_EQ(r.exit_code, 0) << sig << ": " << r.output;
    EXPECT_NE(r.output.find("serve summary"), std::string::npos) << sig << ": " << r.output;
  }
}

}  // namespace
}  // namespace omc
