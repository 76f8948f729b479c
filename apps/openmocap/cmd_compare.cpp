// openmocap compare: every method on the same test frames under each test
// condition (compare/comparison.hpp); writes the markdown fragment (Table 1
// and 2 analogues, Fig. 8 analogue, solve speed, split / seeds / command),
// the Fig. 8 SVG and the full JSON. With --real-take: every method on a real
// take scored against its ASF/AMC reference solve (compare/real_take.hpp),
// its own marked section of --out and a JSON.
#include <fmt/format.h>

#include <fstream>
#include <iostream>

#include "commands.hpp"
#include "torch_missing.hpp"
#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/core/json.hpp"
#include "openmocap/core/json_number.hpp"
#if OPENMOCAP_HAVE_TORCH
#include "openmocap/compare/comparison.hpp"
#include "openmocap/compare/real_take.hpp"
#include "openmocap/compare/report.hpp"
#endif

namespace omc::cli {

#if OPENMOCAP_HAVE_TORCH
namespace {

/// The command line as typed (Linux /proc/self/cmdline), shell-quoted where needed.
std::string command_line() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string out;
  size_t start = 0;
  bool first = true;
  while (start < all.size()) {
    size_t end = all.find('\0', start);
    if (end == std::string::npos) end = all.size();
    std::string a = all.substr(start, end - start);
    start = end + 1;
    if (first) {
      a = "openmocap";
      first = false;
    }
    const bool plain = !a.empty() && a.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                                         "0123456789-_./=,:@+%") == std::string::npos;
    if (!plain) {
      std::string q = "'";
      for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
      a = q + "'";
    }
    out += (out.empty() ? "" : " ") + a;
  }
  return out;
}

std::vector<std::string> split_commas(const std::vector<std::string>& in) {
  std::vector<std::string> out;
  for (const auto& s : in) {
    size_t start = 0;
    while (start <= s.size()) {
      const size_t c = s.find(',', start);
      const std::string part = s.substr(start, c == std::string::npos ? std::string::npos : c - start);
      if (!part.empty()) out.push_back(part);
      if (c == std::string::npos) break;
      start = c + 1;
    }
  }
  return out;
}

std::filesystem::path beside(const std::filesystem::path& out, const std::string& suffix) {
  return out.parent_path() / (out.stem().string() + suffix);
}

/// The --out document read back (empty when new); throws for a broken mark
/// before the (long) run.
std::string existing_document(const std::filesystem::path& md_path, const std::string& begin, const std::string& end) {
  if (!std::filesystem::exists(md_path)) return {};
  std::string doc = read_file(md_path);
  try {
    splice_marked(doc, "", begin, end);
  } catch (const Error& e) {
    throw Error::in_file(md_path.string(), e.what());
  }
  return doc;
}

/// The --real-take run: `o` gives --max-frames and the method settings.
int run_real_take(const std::string& take, const std::string& reference, int window, const std::vector<std::string>& solvers,
                  const CompareOptions& o, const std::string& model, const std::string& out,
                  const std::string& json_out, bool quiet) {
  namespace fs = std::filesystem;
  if (reference.empty()) throw Error("compare: --real-take needs --reference SKELETON.asf:MOTION.amc");
  RealTakeCompareOptions r;
  r.take = take;
  std::tie(r.asf, r.amc) = parse_reference_spec(reference);
  r.solvers = split_commas(solvers);
  r.methods = o.methods;
  r.methods.default_model = model;
  r.take_options.max_frames = o.max_frames;
  r.window = window;
  r.command = command_line();
  if (!quiet) r.log = [](const std::string& line) { std::cerr << line << "\n"; };
  const fs::path md_path = out;
  const fs::path json_path = json_out.empty() ? beside(md_path, ".real-take.json") : fs::path(json_out);
  const std::string existing = existing_document(md_path, kRealTakeBegin, kRealTakeEnd);
  const Json res = run_real_take_comparison(r);
  if (!md_path.parent_path().empty()) fs::create_directories(md_path.parent_path());
  write_file_atomic(md_path, splice_marked(existing, real_take_markdown(res), kRealTakeBegin, kRealTakeEnd));
  save_json(json_path, res);
  for (const auto& m : res["methods"])
    fmt::print("{:<26} JPE {} cm  offset-free {} cm  offset-free JOE {} deg  {} frames\n",
               m["label"].get<std::string>(), format_json_number(m["jpe_cm"]),
               format_json_number(m["jpe_offset_free_cm"]), format_json_number(m["joe_offset_free_deg"]),
               m["frames"].get<int>());
  for (const auto& s : res["skipped"])
    fmt::print("{:<26} skipped: {}\n", s["label"].get<std::string>(), s["reason"].get<std::string>());
  fmt::print("compare: wrote {}, {}\n", md_path.string(), json_path.string());
  return 0;
}

}  // namespace
#endif

Runner register_compare(CLI::App& app) {
  auto* sub = app.add_subcommand("compare", "Every method on the same test frames: tables, Fig. 8 plot, solve speed");
#if OPENMOCAP_HAVE_TORCH
  static std::vector<std::string> data, solvers = {"openmocap", "ik-gt"}, conditions = {"ray+random", "ray", "random"};
  static std::string out, json_out, svg_out, model, figure = "ray+random";
  static CompareOptions o;
  static std::uint64_t seed = 1;
  static bool quiet = false;
  std::string kinds;
  for (const auto& k : method_kinds()) kinds += "\n  " + k.name + ": " + k.description;
  static std::string real_take, reference;
  static int window = 0;
  auto* data_opt = sub->add_option("--data", data, "Dataset folders (manifest.json each); required unless --real-take")
                       ->expected(1, -1);
  auto* real_opt = sub->add_option("--real-take", real_take,
                                   "A real take (C3D, TRC, ...) scored against --reference instead of --data: JPE, "
                                   "offset-free JPE / JOE per method");
  real_opt->excludes(data_opt);
  sub->add_option("--reference", reference, "Reference solve of --real-take: SKELETON.asf:MOTION.amc (same frames)")
      ->needs(real_opt);
  sub->add_option("--window", window, "--real-take: frames per window handed to a method (0: the whole take)")
      ->check(CLI::NonNegativeNumber)
      ->needs(real_opt);
  sub->add_option("--solvers", solvers,
                  "Methods, KIND[@TAG][=ARG] each (space or comma separated); default openmocap ik-gt. Kinds:" + kinds)
      ->expected(1, -1);
  sub->add_option("--out", out, "Markdown file: its compare section is replaced (or appended; a new file is "
                                "created)")
      ->required();
  sub->add_option("--json", json_out, "Full result JSON (default: beside --out, <stem>.compare.json; --real-take: <stem>.real-take.json)");
  sub->add_option("--svg", svg_out, "Fig. 8 plot (default: beside --out, <stem>.occlusion.svg)");
  sub->add_option("--split", o.split, "Split to test on")->check(CLI::IsMember({"train", "val", "test", "all"}));
  sub->add_option("--max-shards", o.max_shards, "Evenly spaced shards of the split (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--max-frames", o.max_frames, "Frames [0, N) of each shard, contiguous (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--conditions", conditions, "Test conditions: ray+random, ray, random (default all)")
      ->expected(1, -1);
  sub->add_option("--figure-condition", figure, "Condition of the Fig. 8 plot");
  sub->add_option("--seed", seed, "Seed of the redrawn corruption (conditions ray, random)");
  sub->add_option("--occlusion-sigma", o.condition.occlusion_sigma,
                  "Random occlusion sigma of condition random (default: the dataset's)")
      ->check(CLI::Range(0.0, 0.5));
  sub->add_option("--shift-sigma", o.condition.shift_sigma, "Shift noise sigma of ray and random (default: the dataset's)")
      ->check(CLI::Range(0.0, 0.5));
  sub->add_option("--model", model, "Model folder of entries without =ARG (openmocap, IK template); default "
                                    "models/default");
  sub->add_option("--calib-frames", o.methods.calib_frames, "IK calibration: the window's first N frames (0: all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--calib-solve-frames", o.methods.calib_solve_frames,
                  "ik-markers calibration: frames in the joint problem")
      ->check(CLI::PositiveNumber);
  sub->add_option("--ik-iterations", o.methods.ik_iterations, "IK: LM iterations per frame")->check(CLI::PositiveNumber);
  sub->add_flag("--quiet", quiet, "No progress lines");
  return [] {
    namespace fs = std::filesystem;
    if (!real_take.empty()) return run_real_take(real_take, reference, window, solvers, o, model, out, json_out, quiet);
    if (data.empty()) throw Error("compare: --data is required (or --real-take TAKE --reference SS.asf:SS_TT.amc)");
    o.data.assign(data.begin(), data.end());
    o.solvers = split_commas(solvers);
    o.conditions.clear();
    for (const auto& c : split_commas(conditions)) o.conditions.push_back(parse_condition(c));
    o.figure_condition = parse_condition(figure);
    o.condition.seed = seed;
    o.methods.default_model = model;
    o.command = command_line();
    if (!quiet) o.log = [](const std::string& line) { std::cerr << line << "\n"; };
    const fs::path md_path = out;
    const fs::path json_path = json_out.empty() ? beside(md_path, ".compare.json") : fs::path(json_out);
    const fs::path svg_path = svg_out.empty() ? beside(md_path, ".occlusion.svg") : fs::path(svg_out);
    // Fail on a bad --out before the (long) run.
    const std::string existing = existing_document(md_path, kCompareBegin, kCompareEnd);

    const Json r = run_comparison(o);
    ReportOptions ro;
    const fs::path base = md_path.parent_path().empty() ? fs::path(".") : md_path.parent_path();
    ro.svg_link = fs::absolute(svg_path).lexically_normal().lexically_relative(fs::absolute(base).lexically_normal())
                      .generic_string();
    const std::string md = comparison_markdown(r, ro);
    if (!md_path.parent_path().empty()) fs::create_directories(md_path.parent_path());
    write_file_atomic(md_path, splice_fragment(existing, md));
    write_file_atomic(svg_path, render_svg(occlusion_plot(r)));
    save_json(json_path, r);
    for (const auto& m : r["methods"]) {
      std::string line = fmt::format("{:<22}", m["label"].get<std::string>());
      for (const auto& c : r["conditions"]) {
        const Json& mc = m["conditions"][c["name"].get<std::string>()];
        line += fmt::format("  {} {} cm / {} deg", c["name"].get<std::string>(), format_json_number(mc["jpe_cm"]),
                            format_json_number(mc["joe_deg"]));
      }
      line += fmt::format("  {:.1f} frames/s", m["frames_per_second"].get<double>());
      fmt::print("{}\n", line);
    }
    fmt::print("compare: wrote {}, {}, {}\n", md_path.string(), svg_path.string(), json_path.string());
    return 0;
  };
#else
  return torch_missing_runner("compare", "compare");
#endif
}

}  // namespace omc::cli
