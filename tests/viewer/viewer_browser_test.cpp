// Browser test of the viewer page: `openmocap view` writes a page for a small
// synthetic take; headless Chromium (Debian's /usr/bin/chromium, software
// WebGL), driven over the DevTools protocol on a pipe, opens it from file://.
// Two samples 1.5 s apart read the frame counter and take screenshots. The
// test fails when the canvas shows nothing (decoded PNG: no skeleton / marker
// pixels), when the two moments look the same, or when the frame counter
// does not advance at the take's fps. Skipped only when chromium is not
// installed or the build has no viewer bundle.
#include <gtest/gtest.h>
#include <zlib.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <iostream>
#include <memory>
#include <thread>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/take/viewer_page.hpp"
#include "test_data.hpp"
#include "body_solution.hpp"
#include "openmocap/body/skinning.hpp"
#include "tiny_solution.hpp"
#include "ws_test_client.hpp"

namespace omc {
namespace {

namespace fs = std::filesystem;

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3
  const std::uint8_t* at(int x, int y) const { return &rgb[(static_cast<size_t>(y) * width + x) * 3]; }
};

std::uint32_t be32(const std::string& s, size_t p) {
  return std::uint32_t(std::uint8_t(s[p])) << 24 | std::uint32_t(std::uint8_t(s[p + 1])) << 16 |
         std::uint32_t(std::uint8_t(s[p + 2])) << 8 | std::uint32_t(std::uint8_t(s[p + 3]));
}

/// A minimal PNG decoder for Chromium's screenshots: 8-bit RGB or RGBA, not
/// interlaced, all five filter types. Throws on anything else.
Image decode_png(const std::string& png) {
  if (png.size() < 8 || png.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) throw Error("not a PNG");
  Image img;
  int channels = 0;
  std::string idat;
  for (size_t p = 8; p + 8 <= png.size();) {
    const std::uint32_t len = be32(png, p);
    const std::string type = png.substr(p + 4, 4);
    if (p + 12 + len > png.size()) throw Error("truncated PNG chunk " + type);
    const std::string data = png.substr(p + 8, len);
    if (type == "IHDR") {
      img.width = static_cast<int>(be32(data, 0));
      img.height = static_cast<int>(be32(data, 4));
      const int depth = std::uint8_t(data[8]), color = std::uint8_t(data[9]), interlace = std::uint8_t(data[12]);
      if (depth != 8 || (color != 2 && color != 6) || interlace != 0)
        throw Error("unsupported PNG (depth " + std::to_string(depth) + ", colour type " + std::to_string(color) + ")");
      channels = color == 6 ? 4 : 3;
    } else if (type == "IDAT") {
      idat += data;
    } else if (type == "IEND") {
      break;
    }
    p += 12 + len;
  }
  if (channels == 0 || img.width <= 0 || img.height <= 0) throw Error("PNG without IHDR");
  const size_t stride = static_cast<size_t>(img.width) * channels;
  std::vector<std::uint8_t> raw((stride + 1) * img.height);
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) != Z_OK ||
      raw_len != raw.size())
    throw Error("bad PNG image data");
  std::vector<std::uint8_t> cur(stride), prev(stride, 0);
  img.rgb.resize(static_cast<size_t>(img.width) * img.height * 3);
  for (int y = 0; y < img.height; ++y) {
    const std::uint8_t* line = &raw[y * (stride + 1)];
    const int filter = line[0];
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= size_t(channels) ? cur[i - channels] : 0, b = prev[i],
                c = i >= size_t(channels) ? prev[i - channels] : 0;
      int pred = 0;
      switch (filter) {
        case 0: pred = 0; break;
        case 1: pred = a; break;
        case 2: pred = b; break;
        case 3: pred = (a + b) / 2; break;
        case 4: {
          const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default: throw Error("bad PNG filter " + std::to_string(filter));
      }
      cur[i] = static_cast<std::uint8_t>(line[1 + i] + pred);
    }
    for (int x = 0; x < img.width; ++x)
      for (int k = 0; k < 3; ++k) img.rgb[(static_cast<size_t>(y) * img.width + x) * 3 + k] = cur[x * channels + k];
    std::swap(cur, prev);
  }
  return img;
}

/// Pixel counts in the 3D viewport, away from the title, legend and bar.
struct SceneStats {
  long bright = 0;  // skeleton, joints, marker highlights (the grid is dim)
  long green = 0;   // visible markers
  long red = 0;     // shifted markers (input)
  long total = 0;
};

SceneStats scene_stats(const Image& img) {
  SceneStats s;
  for (int y = img.height / 8; y < img.height - 60; ++y)
    for (int x = 0; x < img.width * 13 / 20; ++x) {
      const auto* p = img.at(x, y);
      const int r = p[0], g = p[1], b = p[2];
      ++s.total;
      if (std::max({r, g, b}) > 150) ++s.bright;
      if (g > 130 && g > r + 50 && g > b + 40) ++s.green;
      if (r > 170 && r > g + 90 && r > b + 60) ++s.red;
    }
  return s;
}

/// Pixels of the semi-transparent body colour (#e8b48e, lit, over the dark
/// background): warm, red above green above blue. The bones are white, the
/// grid and cameras blue-grey, visible markers green.
long body_pixels(const Image& img) {
  long n = 0;
  for (int y = img.height / 8; y < img.height - 60; ++y)
    for (int x = 0; x < img.width * 13 / 20; ++x) {
      const auto* p = img.at(x, y);
      const int r = p[0], g = p[1], b = p[2];
      if (r > 70 && r > g + 8 && g > b + 4 && r > b + 25) ++n;
    }
  return n;
}

long pixels_differing(const Image& a, const Image& b) {
  long n = 0;
  for (int y = a.height / 8; y < a.height - 60; ++y)
    for (int x = 0; x < a.width * 13 / 20; ++x) {
      const auto *p = a.at(x, y), *q = b.at(x, y);
      if (std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) > 60) ++n;
    }
  return n;
}

std::string find_chromium() {
  if (const char* env = std::getenv("OMC_CHROMIUM"); env && *env) return env;
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(c)) return c;
  return "";
}

/// Headless Chromium driven over the DevTools protocol on a pipe
/// (--remote-debugging-pipe: commands on fd 3, answers on fd 4, each message
/// JSON ended by a NUL), so the test waits in real time, reads the page's
/// test hook and takes screenshots without any extra package.
class Chromium {
 public:
  Chromium(const std::string& binary, const fs::path& profile, const fs::path& log) {
    int to_chrome[2], from_chrome[2];
    if (::pipe(to_chrome) != 0 || ::pipe(from_chrome) != 0) throw Error("pipe() failed");
    pid_ = ::fork();
    if (pid_ < 0) throw Error("fork() failed");
    if (pid_ == 0) {
      ::dup2(to_chrome[0], 3);
      ::dup2(from_chrome[1], 4);
      for (int fd : {to_chrome[0], to_chrome[1], from_chrome[0], from_chrome[1]})
        if (fd > 4) ::close(fd);
      const int devnull = ::open("/dev/null", O_RDWR);
      const int logfd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(devnull, 0);
      ::dup2(devnull, 1);
      ::dup2(logfd >= 0 ? logfd : devnull, 2);
      const std::string profile_arg = "--user-data-dir=" + profile.string();
      // No background networking: the page needs nothing from the network and
      // this machine's network is closed. Software WebGL via SwiftShader.
      std::vector<std::string> args = {binary, "--headless", "--no-sandbox", "--disable-gpu",
                                       "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                                       "--disable-quic", "--no-first-run", "--disable-background-networking",
                                       "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                                       "--mute-audio", "--remote-debugging-pipe", "--window-size=800,600",
                                       profile_arg, "about:blank"};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(binary.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(to_chrome[0]);
    ::close(from_chrome[1]);
    out_ = to_chrome[1];
    in_ = from_chrome[0];
  }
  ~Chromium() {
    if (out_ >= 0) ::close(out_);
    if (in_ >= 0) ::close(in_);
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      for (int i = 0; i < 50; ++i) {
        if (::waitpid(pid_, nullptr, WNOHANG) == pid_) return;
        ::usleep(100000);
      }
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  /// Sends a command and waits for its answer (events are skipped).
  Json call(const std::string& method, Json params = Json::object(), const std::string& session = "",
            double timeout_s = 30) {
    const int id = ++next_id_;
    Json msg = {{"id", id}, {"method", method}, {"params", std::move(params)}};
    if (!session.empty()) msg["sessionId"] = session;
    std::string text = msg.dump();
    text.push_back('\0');
    for (size_t done = 0; done < text.size();) {
      const ssize_t n = ::write(out_, text.data() + done, text.size() - done);
      if (n <= 0) throw Error("chromium closed its DevTools pipe (" + method + ")");
      done += static_cast<size_t>(n);
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      const size_t nul = buffer_.find('\0');
      if (nul != std::string::npos) {
        const Json m = Json::parse(buffer_.substr(0, nul), nullptr, false);
        buffer_.erase(0, nul + 1);
        if (m.is_object() && m.contains("id") && m["id"] == id) {
          if (m.contains("error")) throw Error(method + ": " + m["error"].dump());
          return m.value("result", Json::object());
        }
        continue;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) throw Error("chromium did not answer " + method + " in time");
      pollfd p{in_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[65536];
      const ssize_t n = ::read(in_, buf, sizeof buf);
      if (n <= 0) throw Error("chromium exited (DevTools pipe closed during " + method + ")");
      buffer_.append(buf, static_cast<size_t>(n));
    }
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1, in_ = -1, next_id_ = 0;
  std::string buffer_;
};

/// One tab of the browser at 800 x 600, on a page from file://.
class Page {
 public:
  Page(Chromium& browser, const fs::path& html) : browser_(browser) {
    const Json target = browser.call("Target.createTarget", {{"url", "about:blank"}});
    session_ = browser.call("Target.attachToTarget", {{"targetId", target["targetId"]}, {"flatten", true}})["sessionId"];
    browser.call("Emulation.setDeviceMetricsOverride",
                 {{"width", 800}, {"height", 600}, {"deviceScaleFactor", 1}, {"mobile", false}}, session_);
    browser.call("Page.navigate", {{"url", "file://" + html.string()}}, session_);
  }
  Json eval(const std::string& js) {
    const Json r = browser_.call("Runtime.evaluate", {{"expression", js}, {"returnByValue", true}}, session_);
    if (r.contains("exceptionDetails")) throw Error("page: " + r["exceptionDetails"].dump());
    return r["result"].value("value", Json());
  }
  /// Decoded; also written to `keep` when given (kept when a test fails).
  Image screenshot(const fs::path& keep = {}) {
    const auto png = base64_decode(
        browser_.call("Page.captureScreenshot", {{"format", "png"}}, session_)["data"].get<std::string>());
    if (!png) throw Error("screenshot: not base64");
    if (!keep.empty()) write_file_atomic(keep, *png);
    return decode_png(*png);
  }
  /// Waits until the offline viewer is up (the page is ~1 MB of inlined
  /// script); its state {frames, error, canvas}, or null when it never came.
  Json wait_for_viewer() {
    for (int i = 0; i < 200; ++i) {
      const Json v = eval("JSON.stringify(window.omcViewer ? {frames: omcViewer.frames, error: omcViewer.error || null,"
                          " canvas: !!document.querySelector('#omc-viewport canvas')} : null)");
      if (v.is_string() && v.get<std::string>() != "null") return Json::parse(v.get<std::string>());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return Json();
  }

 private:
  Chromium& browser_;
  std::string session_;
};

void close_browser(Chromium& browser) {
  try {
    browser.call("Browser.close", Json::object(), "", 5);
  } catch (const Error&) {
    // It may close the pipe before answering.
  }
}

struct Sample {
  double t = 0;  // performance.now() in the page, ms
  int frame = -1;
  std::string text;  // #frame
  bool playing = false;
  Image shot;
};

TEST(ViewerBrowser, RendersTheTakeAndPlaysIt) {
  const std::string chromium = find_chromium();
  if (chromium.empty())
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium, or scripts/install-deps.sh); "
                    "set OMC_CHROMIUM to another binary";
  if (!viewer_bundle_available()) GTEST_SKIP() << "this build has no viewer bundle (node/npm missing at build time)";

  const fs::path dir = test::temp_dir("viewer_browser");
  const double fps = 30.0;
  save_json(dir / "tiny.json", test::tiny_solution(300, fps));  // 10 s: one lap, no wrap during the test
  const auto cli = test::run_command("'" + test::cli_path().string() + "' view '" + (dir / "tiny.json").string() +
                                     "' --out '" + (dir / "page.html").string() + "'");
  ASSERT_EQ(cli.exit_code, 0) << cli.output;

  auto owned = std::make_unique<Chromium>(chromium, dir / "profile", dir / "chromium.log");
  Chromium& browser = *owned;
  std::unique_ptr<Page> tab;
  try {
    tab = std::make_unique<Page>(browser, dir / "page.html");
  } catch (const Error& e) {
    FAIL() << e.what() << "\nchromium log: " << read_file(dir / "chromium.log").substr(0, 3000);
  }
  auto eval = [&](const std::string& js) { return tab->eval(js); };
  const Json st = tab->wait_for_viewer();
  ASSERT_TRUE(st.is_object()) << "the viewer did not start";
  ASSERT_TRUE(st["error"].is_null()) << st["error"];
  EXPECT_EQ(st["frames"], 300);
  EXPECT_TRUE(st["canvas"].get<bool>());
  // A result without a body mesh has no body toggle.
  EXPECT_TRUE(eval("document.getElementById('body') === null && !omcViewer.hasBody").get<bool>());

  auto sample = [&] {
    Sample s;
    const Json v = Json::parse(eval("JSON.stringify({t: performance.now(), f: omcViewer.frame(),"
                                    " p: omcViewer.playing(), text: document.getElementById('frame').textContent})")
                                   .get<std::string>());
    s.t = v["t"];
    s.frame = v["f"];
    s.playing = v["p"];
    s.text = v["text"];
    s.shot = tab->screenshot();
    return s;
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const Sample a = sample();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const Sample b = sample();

  // The #frame counter shows the hook's frame and advances at the take's fps.
  EXPECT_TRUE(a.playing);
  EXPECT_EQ(a.text, std::to_string(a.frame));
  EXPECT_EQ(b.text, std::to_string(b.frame));
  const double dt = (b.t - a.t) / 1000.0;
  const int df = b.frame - a.frame;
  std::cout << "frames " << a.frame << " -> " << b.frame << " in " << dt << " s of page time (fps " << fps << ")\n";
  EXPECT_GE(dt, 1.0);
  EXPECT_GT(df, 0) << "the frame counter did not advance";
  EXPECT_GE(df, 0.2 * dt * fps) << "playback far slower than the take's fps";
  // A sample reads the frame of the last animation tick, which may be up to
  // one (clamped, 0.5 s) tick old: allow that much on top.
  EXPECT_LE(df, 1.1 * (dt + 0.5) * fps) << "playback faster than the take's fps";

  // Both screenshots show the scene (skeleton and markers, not just a
  // background), and the subject moved between the two moments.
  for (const Sample* s : {&a, &b}) {
    ASSERT_EQ(s->shot.width, 800);
    ASSERT_EQ(s->shot.height, 600);
    const SceneStats st = scene_stats(s->shot);
    std::cout << "screenshot at frame " << s->frame << ": bright " << st.bright << ", green " << st.green
              << ", red " << st.red << " of " << st.total << " pixels\n";
    EXPECT_GT(st.bright, 300) << "the canvas looks blank";
    EXPECT_GT(st.green, 20) << "no visible-marker pixels";
    EXPECT_GT(st.red, 5) << "no shifted-marker pixels";
  }
  const long moved = pixels_differing(a.shot, b.shot);
  std::cout << "pixels that changed: " << moved << "\n";
  EXPECT_GT(moved, 300) << "the two moments look the same";

  // Pausing stops the counter.
  eval("omcViewer.pause(), 0");
  const int paused_at = eval("omcViewer.frame()").get<int>();
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  EXPECT_EQ(eval("omcViewer.frame()").get<int>(), paused_at);
  EXPECT_FALSE(eval("omcViewer.playing()").get<bool>());
  close_browser(browser);
  owned.reset();  // Chromium has exited: its profile can go
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// Live mode: serve --ws + stream-client feed a `view --live` page; the page
// builds the scene from "hello" and its frame counter follows the stream.
TEST(ViewerBrowser, LivePageFollowsTheStream) {
  const std::string chromium = find_chromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed; set OMC_CHROMIUM to another binary";
  if (!viewer_bundle_available()) GTEST_SKIP() << "this build has no viewer bundle (node/npm missing at build time)";
  const fs::path dir = test::temp_dir("viewer_live");
  const std::string cli = "'" + test::cli_path().string() + "'";
  test::ServeWsProcess server(dir, "--bind 127.0.0.1:0 --ws 127.0.0.1:0 --idle-exit 2 --duration 60 --json '" +
                                       (dir / "serve.json").string() + "'");
  ASSERT_TRUE(server.started()) << "serve did not start: " << server.log();
  const int udp_port = server.udp_port, ws_port = server.ws_port;
  const std::string url = "ws://127.0.0.1:" + std::to_string(ws_port);
  const auto page = test::run_command(cli + " view --live " + url + " --out '" + (dir / "live.html").string() + "'");
  ASSERT_EQ(page.exit_code, 0) << page.output;
  // The client streams while the page watches; serve ends 2 s after it.
  test::CommandResult client;
  std::thread sender;
  {
    auto owned = std::make_unique<Chromium>(chromium, dir / "profile", dir / "chromium.log");
    Chromium& browser = *owned;
    Page tab(browser, dir / "live.html");
    auto eval = [&](const std::string& js) { return tab.eval(js); };
    // Up and past "hello": the scene exists (a canvas) and the hook is live.
    Json st;
    for (int i = 0; i < 200; ++i) {
      const Json v = eval("JSON.stringify(window.omcViewer && omcViewer.live ? {c: omcViewer.connected(),"
                          " canvas: !!document.querySelector('#omc-viewport canvas'), e: omcViewer.error || null} : null)");
      if (v.is_string() && v.get<std::string>() != "null") {
        st = Json::parse(v.get<std::string>());
        if (st["canvas"].get<bool>() || !st["e"].is_null()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(st.is_object() && st["canvas"].get<bool>()) << "no live scene: " << st.dump();
    EXPECT_TRUE(st["c"].get<bool>());
    EXPECT_EQ(eval("getComputedStyle(document.getElementById('timeline').parentNode).display").get<std::string>(),
              "none")
        << "a live page has no timeline";
    EXPECT_EQ(eval("omcViewer.liveFrame()").get<int>(), -1) << "no result before the client starts";
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const Image before = tab.screenshot();
    sender = std::thread([&] {
      client = test::run_command(cli + " stream-client --target 127.0.0.1:" + std::to_string(udp_port) +
                                 " --rate 60 --frames 240 --json '" + (dir / "client.json").string() + "'");
    });
    auto sample = [&] {
      return Json::parse(eval("JSON.stringify({f: omcViewer.liveFrame(), n: omcViewer.messages(),"
                              " text: document.getElementById('frame').textContent,"
                              " counter: document.getElementById('omc-counter').textContent})")
                             .get<std::string>());
    };
    // The client needs a moment to start (it loads the model's layout).
    Json a = sample();
    for (int i = 0; i < 200 && a["f"].get<int>() < 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      a = sample();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // a few frames drawn
    const Image shot = tab.screenshot();
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    const Json b = sample();
    std::cout << "live frames " << a["f"] << " -> " << b["f"] << ", messages " << b["n"] << ", counter '"
              << b["counter"].get<std::string>() << "'\n";
    EXPECT_GE(a["f"].get<int>(), 0) << "no result drawn";
    EXPECT_GT(b["f"].get<int>(), a["f"].get<int>()) << "the live frame did not advance";
    EXPECT_LT(b["f"].get<int>(), 240) << "a frame number the client never sent";
    EXPECT_EQ(b["text"].get<std::string>(), std::to_string(b["f"].get<int>()));
    EXPECT_NE(b["counter"].get<std::string>().find("live"), std::string::npos);
    const SceneStats ss = scene_stats(shot);
    std::cout << "live screenshot: bright " << ss.bright << ", green " << ss.green << " of " << ss.total << "\n";
    EXPECT_GT(ss.bright, 300) << "the live canvas looks blank";
    EXPECT_GT(ss.green, 20) << "no visible-marker pixels";
    EXPECT_GT(pixels_differing(before, shot), 300) << "the results drew nothing (only the empty scene of hello)";
    sender.join();
    close_browser(browser);
  }
  server.join();
  EXPECT_EQ(client.exit_code, 0) << client.output;
  const Json s = load_json(dir / "serve.json");
  EXPECT_GE(s["websocket"]["handshakes"].get<int>(), 1);
  EXPECT_GE(s["websocket"]["results"].get<int>(), 2);
}

// A result with a body mesh (`view --mesh procedural` on a take of the body's
// own skeleton): the body is drawn, the "body" toggle hides and shows it,
// and playback goes on.
TEST(ViewerBrowser, BodyMeshIsDrawnAndToggles) {
  const std::string chromium = find_chromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed; set OMC_CHROMIUM to another binary";
  if (!viewer_bundle_available()) GTEST_SKIP() << "this build has no viewer bundle (node/npm missing at build time)";
  const fs::path dir = test::temp_dir("viewer_body");
  const double fps = 30.0;
  const auto body = make_body(BodyKind::Procedural)->build();
  const Json solution = test::body_solution(*body, 300, fps);
  save_json(dir / "body.json", solution);
  const auto cli = test::run_command("'" + test::cli_path().string() + "' view '" + (dir / "body.json").string() +
                                     "' --mesh procedural --out '" + (dir / "page.html").string() + "'");
  ASSERT_EQ(cli.exit_code, 0) << cli.output;
  std::cout << "page with the procedural body: " << fs::file_size(dir / "page.html") << " bytes\n";
  {
    auto owned = std::make_unique<Chromium>(chromium, dir / "profile", dir / "chromium.log");
    Chromium& browser = *owned;
    Page tab(browser, dir / "page.html");
    const Json st = tab.wait_for_viewer();
    ASSERT_TRUE(st.is_object()) << "the viewer did not start";
    ASSERT_TRUE(st["error"].is_null()) << st["error"];
    EXPECT_TRUE(tab.eval("omcViewer.hasBody").get<bool>());
    EXPECT_TRUE(tab.eval("document.getElementById('body').checked").get<bool>()) << "the body is on by default";
    auto frame = [&] { return tab.eval("omcViewer.frame()").get<int>(); };
    // Let it play a little: the counter advances with the body on.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const int f0 = frame();
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    const int f1 = frame();
    EXPECT_GT(f1, f0) << "the frame counter did not advance";
    // One frame, body on and off (through the page's own checkbox).
    tab.eval("omcViewer.pause(), omcViewer.setFrame(150), 0");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_TRUE(tab.eval("omcViewer.bodyShown()").get<bool>());
    {
      // The page's skinning of frame 150 = the body module's LBS of that
      // frame's joints and rotations, every 97th vertex.
      const int f = 150, J = body->joint_count();
      Pose pose;
      for (int j = 0; j < J; ++j) {
        const Json& p = solution["joints"][f][j];
        const Json& q = solution["rotations"][f][j];
        pose.positions.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
        pose.rotations.emplace_back(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
      }
      SkinWorkspace ws;
      skin(*body, pose, ws);
      Json ids = Json::array();
      for (int i = 0; i < body->vertex_count(); i += 97) ids.push_back(i);
      const Json got = tab.eval("omcViewer.bodyVertices(" + ids.dump() + ")");
      ASSERT_TRUE(got.is_array() && got.size() == ids.size()) << got.dump().substr(0, 200);
      double max_err = 0;
      for (size_t k = 0; k < ids.size(); ++k) {
        const Vec3f& ref = ws.vertices[ids[k].get<int>()];
        const Vec3f x(got[k][0].get<float>(), got[k][1].get<float>(), got[k][2].get<float>());
        max_err = std::max<double>(max_err, (x - ref).norm());
      }
      std::cout << "page skinning vs the body's LBS, " << ids.size() << " vertices: max " << max_err * 1000 << " mm\n";
      EXPECT_LT(max_err, 5e-4);
    }
    const Image on = tab.screenshot(dir / "body_on.png");
    tab.eval("document.getElementById('body').click(), 0");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_FALSE(tab.eval("omcViewer.bodyShown()").get<bool>());
    const Image off = tab.screenshot(dir / "body_off.png");
    const long body_on = body_pixels(on), body_off = body_pixels(off), changed = pixels_differing(on, off);
    std::cout << "body-colour pixels: " << body_on << " with the body, " << body_off << " without; " << changed
              << " pixels changed\n";
    EXPECT_GT(body_on, 2000) << "the body is not drawn";
    EXPECT_LT(body_off * 5, body_on) << "the toggle did not hide the body";
    EXPECT_GT(changed, 1000);
    EXPECT_GT(scene_stats(off).green, 20) << "markers are still drawn without the body";
    // Back on, and playing again.
    tab.eval("document.getElementById('body').click(), omcViewer.play(), 0");
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    EXPECT_TRUE(tab.eval("omcViewer.bodyShown()").get<bool>());
    EXPECT_GT(frame(), 150) << "the frame counter did not advance after the toggle";
    EXPECT_TRUE(tab.eval("document.getElementById('frame').textContent === String(omcViewer.frame())").get<bool>());
    close_browser(browser);
  }
  if (HasFailure()) {
    std::cout << "screenshots kept in " << dir << "\n";
    return;
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace omc
