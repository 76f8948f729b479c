#include "openmocap/io/bvh.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <optional>

#include "openmocap/core/error.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/skeleton/joint_names.hpp"

namespace omc {
namespace {

constexpr const char* kChannelNames[6] = {"Xposition", "Yposition", "Zposition",
                                          "Xrotation", "Yrotation", "Zrotation"};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

bool parse_number(std::string_view t, double& v) { return parse_double(t, v); }

struct Token {
  std::string_view text;
  std::int64_t line = 0;
};

class Lexer {
 public:
  Lexer(std::string_view s, const std::string& file) : s_(s), file_(file) {}
  Token next() {
    while (pos_ < s_.size() && is_space(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= s_.size()) return {{}, line_};
    const size_t start = pos_;
    if (s_[pos_] == '{' || s_[pos_] == '}') {
      ++pos_;
    } else {
      while (pos_ < s_.size() && !is_space(s_[pos_]) && s_[pos_] != '{' && s_[pos_] != '}') ++pos_;
    }
    return {s_.substr(start, pos_ - start), line_};
  }
  Token expect_any(const char* what) {
    Token t = next();
    if (t.text.empty()) throw Error::at_line(file_, t.line, std::string("unexpected end of file, expected ") + what);
    return t;
  }
  void expect(std::string_view word, const char* context) {
    Token t = expect_any(std::string(word).c_str());
    if (!iequals(t.text, word))
      throw Error::at_line(file_, t.line,
                           std::string("expected '") + std::string(word) + "' " + context + ", found '" +
                               std::string(t.text) + "'");
  }
  double number(const char* what) {
    Token t = expect_any(what);
    double v = 0;
    if (!parse_number(t.text, v))
      throw Error::at_line(file_, t.line, std::string("expected ") + what + ", found '" + std::string(t.text) + "'");
    if (!std::isfinite(v))
      throw Error::at_line(file_, t.line, std::string("expected a finite ") + what + ", found '" + std::string(t.text) + "'");
    return v;
  }
  // Moves past the end of the current line; returns false when something
  // other than white space is left on it.
  bool finish_line() {
    while (pos_ < s_.size() && s_[pos_] != '\n') {
      if (!is_space(s_[pos_])) return false;
      ++pos_;
    }
    if (pos_ < s_.size()) {
      ++pos_;
      ++line_;
    }
    return true;
  }
  size_t pos() const { return pos_; }
  std::int64_t line() const { return line_; }

 private:
  std::string_view s_;
  const std::string& file_;
  size_t pos_ = 0;
  std::int64_t line_ = 1;
};

struct BvhJoint {
  std::string name;
  int parent = -1;
  Vec3 offset = Vec3::Zero();
  bool has_offset = false;
  std::vector<int> channels;  // 0..2 position X/Y/Z, 3..5 rotation X/Y/Z
  int first_channel = 0;
  std::optional<Vec3> end_site;
  std::int64_t line = 0;
  int pos_channel[3] = {-1, -1, -1};  // column of X/Y/Z position, -1 = none
  bool varying = false;
};

// Unit axes of the file's X, Y, Z in the output world.
std::array<Vec3, 3> output_axes(bool y_up) {
  const Mat3 a = y_up ? y_up_to_z_up() : Mat3::Identity();
  return {Vec3(a.col(0)), Vec3(a.col(1)), Vec3(a.col(2))};
}

}  // namespace

double skeleton_span(const Skeleton& sk) {
  const int n = sk.size();
  std::vector<double> down(n, 0.0), top1(n, 0.0), top2(n, 0.0);
  auto add = [&](int j, double v) {
    if (v > top1[j]) {
      top2[j] = top1[j];
      top1[j] = v;
    } else if (v > top2[j]) {
      top2[j] = v;
    }
  };
  for (int j = 0; j < n; ++j)
    if (sk.has_end_site(j)) add(j, sk.end_site(j).norm());
  double best = 0;
  for (int j = n - 1; j >= 0; --j) {
    down[j] = top1[j];
    best = std::max(best, top1[j] + top2[j]);
    if (const int p = sk.parent(j); p >= 0) add(p, sk.offset(j).norm() + down[j]);
  }
  return best;
}

double bvh_auto_scale(double span, std::string* reason) {
  struct Unit {
    double m;
    const char* name;
  };
  static constexpr Unit units[] = {{1.0, "m"},
                                   {0.0254 / 0.45, "ASF units (0.0254/0.45 m)"},
                                   {0.0254, "inches"},
                                   {0.01, "cm"},
                                   {0.001, "mm"}};
  constexpr double kHumanSpan = 2.0;  // metres, fingertip to toe tip
  if (!(span > 0) || !std::isfinite(span)) {
    if (reason) *reason = "auto: skeleton has no extent -> m";
    return 1.0;
  }
  const Unit* best = &units[0];
  double best_err = 1e300;
  for (const Unit& u : units) {
    const double err = std::abs(std::log(span * u.m / kHumanSpan));
    if (err < best_err) {
      best_err = err;
      best = &u;
    }
  }
  if (reason) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "auto: span %.4g file units; %s gives %.3g m (closest to %.1f m)", span,
                  best->name, span * best->m, kHumanSpan);
    *reason = buf;
  }
  return best->m;
}

MotionFile read_bvh(const std::filesystem::path& path, const BvhReadOptions& options) {
  const std::string text = read_file(path);
  return parse_bvh(text, path.string(), options);
}

MotionFile parse_bvh(std::string_view text, const std::string& file, const BvhReadOptions& options) {
  if (options.scale < 0 || !std::isfinite(options.scale))
    throw Error("BvhReadOptions::scale must be >= 0 (0 = auto)");
  Lexer lex(text, file);
  lex.expect("HIERARCHY", "at the start of a BVH file");
  lex.expect("ROOT", "after HIERARCHY");

  std::vector<BvhJoint> joints;
  int total_channels = 0;
  constexpr int kMaxJoints = 10000;
  auto open_joint = [&](int parent, std::int64_t line) {
    Token name = lex.expect_any("a joint name");
    if (name.text == "{" || name.text == "}")
      throw Error::at_line(file, name.line, "expected a joint name, found '" + std::string(name.text) + "'");
    if (static_cast<int>(joints.size()) >= kMaxJoints)
      throw Error::at_line(file, name.line, "more than 10000 joints");
    lex.expect("{", "after the joint name");
    BvhJoint j;
    j.name = std::string(name.text);
    j.parent = parent;
    j.line = line;
    joints.push_back(std::move(j));
    return static_cast<int>(joints.size()) - 1;
  };
  int current = open_joint(-1, lex.line());
  while (current >= 0) {
    Token t = lex.expect_any("OFFSET, CHANNELS, JOINT, End Site or '}'");
    BvhJoint& j = joints[current];
    if (iequals(t.text, "OFFSET")) {
      for (int k = 0; k < 3; ++k) j.offset[k] = lex.number("an OFFSET coordinate");
      j.has_offset = true;
    } else if (iequals(t.text, "CHANNELS")) {
      if (!j.channels.empty()) throw Error::at_line(file, t.line, "second CHANNELS line for joint '" + j.name + "'");
      Token c = lex.expect_any("a channel count");
      int n = -1;
      auto r = std::from_chars(c.text.data(), c.text.data() + c.text.size(), n);
      if (r.ec != std::errc() || r.ptr != c.text.data() + c.text.size() || n < 0 || n > 6)
        throw Error::at_line(file, c.line, "expected a channel count 0..6, found '" + std::string(c.text) + "'");
      j.first_channel = total_channels;
      for (int k = 0; k < n; ++k) {
        Token cn = lex.expect_any("a channel name");
        int id = -1;
        for (int m = 0; m < 6; ++m)
          if (iequals(cn.text, kChannelNames[m])) id = m;
        if (id < 0)
          throw Error::at_line(file, cn.line,
                               "expected a channel name (Xposition ... Zrotation), found '" + std::string(cn.text) + "'");
        if (std::find(j.channels.begin(), j.channels.end(), id) != j.channels.end())
          throw Error::at_line(file, cn.line, "channel " + std::string(cn.text) + " repeated for joint '" + j.name + "'");
        if (id < 3) j.pos_channel[id] = total_channels + k;
        j.channels.push_back(id);
      }
      total_channels += n;
    } else if (iequals(t.text, "JOINT")) {
      if (!j.has_offset) throw Error::at_line(file, t.line, "joint '" + j.name + "' needs an OFFSET before its children");
      current = open_joint(current, t.line);
    } else if (iequals(t.text, "End")) {
      lex.expect("Site", "after 'End'");
      lex.expect("{", "after 'End Site'");
      lex.expect("OFFSET", "in End Site");
      Vec3 e;
      for (int k = 0; k < 3; ++k) e[k] = lex.number("an OFFSET coordinate");
      lex.expect("}", "closing End Site");
      if (j.end_site) throw Error::at_line(file, t.line, "second End Site under joint '" + j.name + "'");
      j.end_site = e;
    } else if (t.text == "}") {
      if (!j.has_offset) throw Error::at_line(file, t.line, "joint '" + j.name + "' has no OFFSET");
      current = j.parent;
    } else if (iequals(t.text, "ROOT")) {
      throw Error::at_line(file, t.line, "a second ROOT inside a joint; expected OFFSET, CHANNELS, JOINT, End Site or '}'");
    } else {
      throw Error::at_line(file, t.line,
                           "expected OFFSET, CHANNELS, JOINT, End Site or '}', found '" + std::string(t.text) + "'");
    }
  }
  {
    Token t = lex.expect_any("MOTION");
    if (iequals(t.text, "ROOT")) throw Error::at_line(file, t.line, "more than one ROOT is not supported");
    if (!iequals(t.text, "MOTION"))
      throw Error::at_line(file, t.line, "expected MOTION after the hierarchy, found '" + std::string(t.text) + "'");
  }
  // Frames: N
  int frames = 0;
  {
    Token t = lex.expect_any("'Frames:'");
    if (iequals(t.text, "Frames")) {
      lex.expect(":", "after 'Frames'");
    } else if (!iequals(t.text, "Frames:")) {
      throw Error::at_line(file, t.line, "expected 'Frames:', found '" + std::string(t.text) + "'");
    }
    Token n = lex.expect_any("a frame count");
    auto r = std::from_chars(n.text.data(), n.text.data() + n.text.size(), frames);
    if (r.ec != std::errc() || r.ptr != n.text.data() + n.text.size() || frames < 0)
      throw Error::at_line(file, n.line, "expected a frame count >= 0, found '" + std::string(n.text) + "'");
  }
  double frame_time = 0;
  std::int64_t frame_time_line = 0;
  {
    lex.expect("Frame", "(expected 'Frame Time:')");
    Token t = lex.expect_any("'Time:'");
    if (iequals(t.text, "Time")) {
      lex.expect(":", "after 'Frame Time'");
    } else if (!iequals(t.text, "Time:")) {
      throw Error::at_line(file, t.line, "expected 'Frame Time:', found 'Frame " + std::string(t.text) + "'");
    }
    frame_time = lex.number("a frame time in seconds");
    frame_time_line = lex.line();
    if (!(frame_time > 0)) throw Error::at_line(file, frame_time_line, "Frame Time must be > 0 seconds");
    if (!lex.finish_line()) throw Error::at_line(file, frame_time_line, "unexpected text after the Frame Time");
  }

  // Frame lines.
  const int C = total_channels;
  if (frames > 0 && C > 0 && static_cast<size_t>(frames) > (text.size() - lex.pos()) / 2 / static_cast<size_t>(C) + 1)
    throw Error::at_line(file, lex.line(),
                         "Frames: " + std::to_string(frames) + " cannot fit in the rest of the file (truncated?)");
  std::vector<double> values(static_cast<size_t>(frames) * C);
  {
    size_t pos = lex.pos();
    std::int64_t line = lex.line();
    int f = 0;
    while (pos < text.size()) {
      size_t eol = text.find('\n', pos);
      if (eol == std::string_view::npos) eol = text.size();
      const char* p = text.data() + pos;
      const char* end = text.data() + eol;
      int count = 0;
      double* row = f < frames ? values.data() + static_cast<size_t>(f) * C : nullptr;
      while (true) {
        while (p < end && is_space(*p)) ++p;
        if (p >= end) break;
        const char* tok = p;
        while (p < end && !is_space(*p)) ++p;
        if (count == 0 && f >= frames)
          throw Error::at_line(file, line,
                               "more frame lines than 'Frames: " + std::to_string(frames) + "'");
        double v = 0;
        if (!parse_number(std::string_view(tok, static_cast<size_t>(p - tok)), v))
          throw Error::at_line(file, line,
                               "expected a number (value " + std::to_string(count + 1) + " of " + std::to_string(C) +
                                   "), found '" + std::string(tok, static_cast<size_t>(p - tok)) + "'");
        if (!std::isfinite(v))
          throw Error::at_line(file, line,
                               "value " + std::to_string(count + 1) + " is not finite ('" +
                                   std::string(tok, static_cast<size_t>(p - tok)) + "')");
        if (count < C) row[count] = v;
        ++count;
      }
      if (count > 0) {
        if (count != C)
          throw Error::at_line(file, line,
                               "frame " + std::to_string(f) + " has " + std::to_string(count) + " values, expected " +
                                   std::to_string(C) + " (the CHANNELS total)");
        ++f;
      }
      pos = eol + 1;
      if (eol < text.size()) ++line;
    }
    if (f < frames && C > 0)
      throw Error::at_line(file, line,
                           "file ends after " + std::to_string(f) + " of " + std::to_string(frames) +
                               " frames ('Frames: " + std::to_string(frames) + "'; truncated?)");
  }

  const int n = static_cast<int>(joints.size());
  auto value = [&](int f, int column) { return values[static_cast<size_t>(f) * C + column]; };
  // Constant position channels of non-root joints replace the offset.
  constexpr double kTol = 1e-5;
  for (int j = 1; j < n; ++j) {
    BvhJoint& bj = joints[j];
    for (int k = 0; k < 3; ++k) {
      const int col = bj.pos_channel[k];
      if (col < 0 || frames == 0) continue;
      double lo = value(0, col), hi = lo;
      for (int f = 1; f < frames; ++f) {
        lo = std::min(lo, value(f, col));
        hi = std::max(hi, value(f, col));
      }
      if (hi - lo > kTol * std::max(1.0, std::abs(lo)))
        bj.varying = true;
      else
        bj.offset[k] = value(0, col);
    }
  }
  int root_children = 0;
  for (int c = 1; c < n; ++c) root_children += joints[c].parent == 0;
  int fold_child = -1;
  for (int j = 1; j < n; ++j) {
    if (!joints[j].varying) continue;
    if (fold_child < 0 && joints[j].parent == 0 && root_children == 1) {
      fold_child = j;
      continue;
    }
    throw Error::at_line(file, joints[j].line,
                         "joint '" + joints[j].name +
                             "' has position channels that change over the take; only the root (or the single "
                             "child of the root) may translate in this model");
  }

  // Per-frame local transform in file units / file axes.
  auto translation = [&](int j, int f) {
    Vec3 t = joints[j].offset;
    if (frames > 0)
      for (int k = 0; k < 3; ++k)
        if (joints[j].pos_channel[k] >= 0) t[k] = value(f, joints[j].pos_channel[k]);
    return t;
  };
  const auto axes_out = output_axes(options.y_up);
  const std::array<Vec3, 3> axes_file = {Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()};
  auto rotation = [&](int j, int f, const std::array<Vec3, 3>& axes) {
    Quat q = Quat::Identity();
    const BvhJoint& bj = joints[j];
    for (size_t k = 0; k < bj.channels.size(); ++k) {
      const int ch = bj.channels[k];
      if (ch < 3) continue;
      q = q * Quat(Eigen::AngleAxisd(deg2rad(value(f, bj.first_channel + static_cast<int>(k))), axes[ch - 3]));
    }
    return q;
  };

  // Joint list of the output (the static root dropped when folded).
  std::vector<int> src;  // output joint -> source joint
  std::vector<int> out_index(n, -1);
  for (int j = 0; j < n; ++j) {
    if (fold_child >= 0 && j == 0) continue;
    out_index[j] = static_cast<int>(src.size());
    src.push_back(j);
  }
  MotionFile mf;
  mf.format = "bvh";
  std::vector<std::string> names;
  for (int j : src) names.push_back(joints[j].name);
  Vec3 root_rest_offset = joints[0].offset;
  if (fold_child >= 0) {
    root_rest_offset = translation(0, 0) + rotation(0, 0, axes_file) * joints[fold_child].offset;
    mf.notes.push_back("root '" + joints[0].name + "' dropped: its only child '" + joints[fold_child].name +
                       "' has translating position channels and becomes the root (world motion of every other "
                       "joint is kept exactly; the dropped root's own trajectory is not)");
  }
  // File-unit skeleton for the scale rule.
  Skeleton raw;
  for (size_t o = 0; o < src.size(); ++o) {
    const int j = src[o];
    const int p = joints[j].parent;
    raw.add_joint(names[o], o == 0 ? -1 : out_index[p], o == 0 ? root_rest_offset : joints[j].offset);
    if (joints[j].end_site) raw.set_end_site(static_cast<int>(o), *joints[j].end_site);
  }
  if (options.scale > 0) {
    mf.scale_m_per_unit = options.scale;
    mf.scale_reason = "given: " + std::to_string(options.scale) + " m per file unit";
  } else {
    mf.scale_m_per_unit = bvh_auto_scale(skeleton_span(raw), &mf.scale_reason);
  }
  const double s = mf.scale_m_per_unit;
  const Mat3 A = options.y_up ? y_up_to_z_up() : Mat3::Identity();
  mf.converted_from_y_up = options.y_up;
  const std::vector<std::string> canon = canonical_joint_names(names);
  for (int o = 0; o < raw.size(); ++o) {
    mf.skeleton.add_joint(canon[o], raw.parent(o), A * raw.offset(o) * s);
    if (raw.has_end_site(o)) mf.skeleton.set_end_site(o, A * raw.end_site(o) * s);
  }
  mf.original_names = names;
  if (detect_joint_naming(names) == JointNaming::Daz && frames > 0) mf.reference_frames = 1;

  double fps = 1.0 / frame_time;
  if (std::abs(fps - std::round(fps)) < 1e-4 * fps) fps = std::round(fps);
  const int J = static_cast<int>(src.size());
  mf.motion = Motion::identity(frames, J, fps);
  for (int f = 0; f < frames; ++f) {
    Vec3 root_t = translation(0, f);
    Quat root_q = rotation(0, f, axes_file);
    if (fold_child >= 0) {
      root_t = root_t + root_q * translation(fold_child, f);
      root_q = root_q * rotation(fold_child, f, axes_file);
    }
    mf.motion.root_positions[f] = A * root_t * s;
    Quat qz(A * root_q.toRotationMatrix() * A.transpose());
    mf.motion.rotation(f, 0) = qz.normalized();
    for (int o = 1; o < J; ++o) mf.motion.rotation(f, o) = rotation(src[o], f, axes_out).normalized();
  }
  return mf;
}

// ---------------------------------------------------------------- writer

namespace {

void append_number(std::string& out, double v, int precision) {
  if (std::abs(v) < 0.5 * std::pow(10.0, -precision)) v = 0.0;  // no "-0.000"
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision);
  if (r.ec != std::errc()) {
    r = std::to_chars(buf, buf + sizeof buf, v);
  }
  out.append(buf, r.ptr);
}

}  // namespace

std::string format_bvh(const Skeleton& sk, const Motion& motion, const BvhWriteOptions& options) {
  const int n = sk.size();
  if (n == 0) throw Error("write_bvh: the skeleton has no joints");
  if (motion.joints != n) throw Error("write_bvh: motion and skeleton differ in joint count");
  if (static_cast<int>(motion.root_positions.size()) != motion.frames ||
      motion.local_rotations.size() != static_cast<size_t>(motion.frames) * n)
    throw Error("write_bvh: motion arrays do not match its frame count");
  if (!(motion.fps > 0)) throw Error("write_bvh: fps must be > 0");
  if (!(options.units_per_metre > 0)) throw Error("write_bvh: units_per_metre must be > 0");
  if (options.precision < 1 || options.precision > 17) throw Error("write_bvh: precision must be 1..17");
  const Mat3 A = options.y_up ? y_up_to_z_up() : Mat3::Identity();
  const Mat3 At = A.transpose();
  const double u = options.units_per_metre;
  const int prec = options.precision;
  std::string rot_channels;
  for (int k = 0; k < 3; ++k) {
    if (k) rot_channels += ' ';
    rot_channels += static_cast<char>('X' + options.order.axes[k]);
    rot_channels += "rotation";
  }
  std::string out;
  out.reserve(static_cast<size_t>(motion.frames) * n * 3 * (prec + 6) + 4096);
  out += "HIERARCHY\n";
  std::vector<std::vector<int>> kids(n);
  for (int j = 1; j < n; ++j) kids[sk.parent(j)].push_back(j);
  std::vector<int> order;  // joint order of the channels (depth first)
  auto indent = [&](int d) { out.append(static_cast<size_t>(d), '\t'); };
  auto offset_line = [&](int d, const Vec3& o) {
    indent(d);
    out += "OFFSET ";
    const Vec3 f = At * o * u;
    for (int k = 0; k < 3; ++k) {
      if (k) out += ' ';
      append_number(out, f[k], prec);
    }
    out += '\n';
  };
  // Iterative depth-first write.
  struct Item {
    int joint;
    int depth;
    bool close;
  };
  std::vector<Item> stack{{0, 0, false}};
  while (!stack.empty()) {
    Item it = stack.back();
    stack.pop_back();
    const int j = it.joint, d = it.depth;
    if (it.close) {
      if (kids[j].empty()) {
        indent(d + 1);
        out += "End Site\n";
        indent(d + 1);
        out += "{\n";
        offset_line(d + 2, sk.has_end_site(j) ? sk.end_site(j) : Vec3::Zero());
        indent(d + 1);
        out += "}\n";
      }
      indent(d);
      out += "}\n";
      continue;
    }
    order.push_back(j);
    indent(d);
    out += j == 0 ? "ROOT " : "JOINT ";
    out += sk.name(j);
    out += '\n';
    indent(d);
    out += "{\n";
    offset_line(d + 1, sk.offset(j));
    indent(d + 1);
    out += j == 0 ? "CHANNELS 6 Xposition Yposition Zposition " : "CHANNELS 3 ";
    out += rot_channels;
    out += '\n';
    stack.push_back({j, d, true});
    for (auto c = kids[j].rbegin(); c != kids[j].rend(); ++c) stack.push_back({*c, d + 1, false});
  }
  out += "MOTION\nFrames: ";
  out += std::to_string(motion.frames);
  out += "\nFrame Time: ";
  {
    char buf[64];
    auto r = std::to_chars(buf, buf + sizeof buf, 1.0 / motion.fps, std::chars_format::general, 12);
    out.append(buf, r.ptr);
  }
  out += '\n';
  for (int f = 0; f < motion.frames; ++f) {
    const Vec3 p = At * motion.root_positions[f] * u;
    for (int k = 0; k < 3; ++k) {
      append_number(out, p[k], prec);
      out += ' ';
    }
    for (size_t o = 0; o < order.size(); ++o) {
      const int j = order[o];
      const Mat3 R = At * motion.rotation(f, j).normalized().toRotationMatrix() * A;
      const Vec3 e = matrix_to_euler(options.order, R);
      for (int k = 0; k < 3; ++k) {
        append_number(out, rad2deg(e[k]), prec);
        if (k < 2 || o + 1 < order.size()) out += ' ';
      }
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
               const BvhWriteOptions& options) {
  write_file_atomic(path, format_bvh(skeleton, motion, options));
}

}  // namespace omc
