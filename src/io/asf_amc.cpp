#include "openmocap/io/asf_amc.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <unordered_map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/core/file.hpp"
#include "openmocap/skeleton/joint_names.hpp"

namespace omc {
namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Splits on white space; '(' and ')' also separate (ASF limits).
void tokens(std::string_view line, std::vector<std::string_view>& out, bool parens = false) {
  out.clear();
  size_t i = 0;
  auto sep = [&](char c) { return is_space(c) || (parens && (c == '(' || c == ')')); };
  while (i < line.size()) {
    while (i < line.size() && sep(line[i])) ++i;
    if (i >= line.size()) break;
    const size_t s = i;
    while (i < line.size() && !sep(line[i])) ++i;
    out.push_back(line.substr(s, i - s));
  }
}

bool parse_number(std::string_view t, double& v) { return parse_double(t, v); }

double number(const std::string& file, std::int64_t line, std::string_view t, const char* what,
              bool allow_inf = false) {
  double v = 0;
  if (!parse_number(t, v))
    throw Error::at_line(file, line, std::string("expected ") + what + ", found '" + std::string(t) + "'");
  if (std::isnan(v) || (!allow_inf && !std::isfinite(v)))
    throw Error::at_line(file, line, std::string("expected a finite ") + what + ", found '" + std::string(t) + "'");
  return v;
}

bool parse_dof(std::string_view t, AsfDof& d) {
  static constexpr std::pair<const char*, AsfDof> names[] = {
      {"tx", AsfDof::TX}, {"ty", AsfDof::TY}, {"tz", AsfDof::TZ}, {"rx", AsfDof::RX},
      {"ry", AsfDof::RY}, {"rz", AsfDof::RZ}, {"l", AsfDof::L}};
  for (auto& [n, v] : names)
    if (iequals(t, n)) {
      d = v;
      return true;
    }
  return false;
}

// Fixed-axis rotation in the order of `letters` (first letter applied
// first): R = R_{l2} R_{l1} R_{l0}; angles per X, Y, Z.
Mat3 fixed_axis_matrix(const std::string& file, std::int64_t line, std::string_view letters, const Vec3& xyz) {
  EulerOrder o;
  try {
    o = EulerOrder::parse(letters);
  } catch (const Error&) {
    throw Error::at_line(file, line, "expected an axis order such as XYZ, found '" + std::string(letters) + "'");
  }
  Mat3 R = Mat3::Identity();
  for (int k = 0; k < 3; ++k) R = axis_rotation(o.axes[k], xyz[o.axes[k]]) * R;
  return R;
}

struct Section {
  std::string_view key;
};

}  // namespace

int AsfSkeleton::find_bone(std::string_view n) const {
  for (size_t i = 0; i < bones.size(); ++i)
    if (bones[i].name == n) return static_cast<int>(i);
  return -1;
}

AsfSkeleton read_asf(const std::filesystem::path& path, const AsfReadOptions& options) {
  const std::string text = read_file(path);
  return parse_asf(text, path.string(), options);
}

AsfSkeleton parse_asf(std::string_view text, const std::string& file, const AsfReadOptions& options) {
  AsfSkeleton a;
  a.file = file;
  a.y_up = options.y_up;
  const std::vector<std::string_view> lines = split_lines(text);
  std::vector<std::string_view> tk;
  AsfBone root;
  root.name = "root";
  root.id = 0;
  std::string root_axis = "XYZ";
  Vec3 root_orientation = Vec3::Zero();
  std::int64_t root_axis_line = 0;
  bool have_bonedata = false, have_hierarchy = false, have_root = false;
  std::vector<AsfBone> bones;
  std::vector<std::int64_t> axis_line;  // per bone
  std::vector<std::pair<std::string_view, std::int64_t>> hier_children;  // (child, line) unused
  std::vector<std::vector<std::string_view>> hierarchy;                   // lines of names
  std::vector<std::int64_t> hierarchy_lines;
  std::string section;
  const size_t n = lines.size();
  size_t i = 0;
  const double deg = kPi / 180.0;
  // Angles are converted after :units is known; collect raw values.
  struct RawAngles {
    Vec3 v;
    std::string order;
    std::int64_t line;
  };
  std::vector<RawAngles> bone_axes;
  bool in_bone = false;
  AsfBone cur;
  RawAngles cur_axis{Vec3::Zero(), "XYZ", 0};
  bool cur_has_name = false, cur_has_dir = false, cur_has_len = false;
  bool in_hier_block = false;
  for (; i < n; ++i) {
    const std::int64_t ln = static_cast<std::int64_t>(i) + 1;
    tokens(lines[i], tk, section == ":bonedata");
    if (tk.empty() || tk[0][0] == '#') continue;
    if (tk[0][0] == ':') {
      if (in_bone) throw Error::at_line(file, ln, "expected 'end' closing the bone before " + std::string(tk[0]));
      if (in_hier_block) throw Error::at_line(file, ln, "expected 'end' closing :hierarchy before " + std::string(tk[0]));
      section.assign(tk[0].begin(), tk[0].end());
      for (auto& c : section) c = ascii_lower(c);
      if (section == ":name" && tk.size() > 1) a.name = std::string(tk[1]);
      if (section == ":bonedata") have_bonedata = true;
      if (section == ":hierarchy") have_hierarchy = true;
      if (section == ":root") {
        have_root = true;
        root.line = ln;
      }
      if (section == ":units") {
        // Values may follow on the same line in some writers.
        for (size_t k = 1; k + 1 < tk.size(); k += 2) {
          if (iequals(tk[k], "mass")) a.mass_unit = number(file, ln, tk[k + 1], "a mass unit");
          if (iequals(tk[k], "length")) a.length_unit = number(file, ln, tk[k + 1], "a length unit");
          if (iequals(tk[k], "angle")) a.degrees = !iequals(tk[k + 1], "rad");
        }
      }
      if (section == ":bonedata") tokens(lines[i], tk, true);
      continue;
    }
    if (section == ":units") {
      if (tk.size() < 2) throw Error::at_line(file, ln, "expected 'mass|length|angle <value>' in :units");
      if (iequals(tk[0], "mass")) {
        a.mass_unit = number(file, ln, tk[1], "a mass unit");
      } else if (iequals(tk[0], "length")) {
        a.length_unit = number(file, ln, tk[1], "a length unit");
        if (!(a.length_unit > 0)) throw Error::at_line(file, ln, "the :units length must be > 0");
      } else if (iequals(tk[0], "angle")) {
        if (iequals(tk[1], "deg"))
          a.degrees = true;
        else if (iequals(tk[1], "rad"))
          a.degrees = false;
        else
          throw Error::at_line(file, ln, "expected 'angle deg' or 'angle rad', found '" + std::string(tk[1]) + "'");
      }
    } else if (section == ":root") {
      if (iequals(tk[0], "order")) {
        root.dofs.clear();
        for (size_t k = 1; k < tk.size(); ++k) {
          AsfDof d;
          if (!parse_dof(tk[k], d) || d == AsfDof::L)
            throw Error::at_line(file, ln, "expected a root order channel (TX TY TZ RX RY RZ), found '" +
                                               std::string(tk[k]) + "'");
          if (std::find(root.dofs.begin(), root.dofs.end(), d) != root.dofs.end())
            throw Error::at_line(file, ln, "root order repeats '" + std::string(tk[k]) + "'");
          root.dofs.push_back(d);
        }
      } else if (iequals(tk[0], "axis")) {
        if (tk.size() != 2) throw Error::at_line(file, ln, "expected 'axis XYZ' (an order of X, Y, Z) in :root");
        root_axis = std::string(tk[1]);
        root_axis_line = ln;
      } else if (iequals(tk[0], "position") || iequals(tk[0], "orientation")) {
        if (tk.size() != 4) throw Error::at_line(file, ln, "expected 3 numbers after " + std::string(tk[0]));
        Vec3 v;
        for (int k = 0; k < 3; ++k) v[k] = number(file, ln, tk[k + 1], "a coordinate");
        (iequals(tk[0], "position") ? a.root_position : root_orientation) = v;
      }
    } else if (section == ":bonedata") {
      if (!in_bone) {
        if (!iequals(tk[0], "begin"))
          throw Error::at_line(file, ln, "expected 'begin' of a bone in :bonedata, found '" + std::string(tk[0]) + "'");
        in_bone = true;
        cur = AsfBone();
        cur.line = ln;
        cur_axis = RawAngles{Vec3::Zero(), "XYZ", ln};
        cur_has_name = cur_has_dir = cur_has_len = false;
        continue;
      }
      const std::string_view key = tk[0];
      if (iequals(key, "end")) {
        if (!cur_has_name) throw Error::at_line(file, ln, "bone without 'name' (begin at line " + std::to_string(cur.line) + ")");
        if (!cur_has_dir) throw Error::at_line(file, ln, "bone '" + cur.name + "' has no 'direction'");
        if (!cur_has_len) throw Error::at_line(file, ln, "bone '" + cur.name + "' has no 'length'");
        if (cur.limits.size() != 0 && cur.limits.size() != cur.dofs.size())
          throw Error::at_line(file, ln, "bone '" + cur.name + "': expected " + std::to_string(cur.dofs.size()) +
                                             " limits (one per dof), found " + std::to_string(cur.limits.size()));
        bones.push_back(std::move(cur));
        bone_axes.push_back(cur_axis);
        in_bone = false;
      } else if (iequals(key, "id")) {
        if (tk.size() != 2) throw Error::at_line(file, ln, "expected 'id <number>'");
        const double id = number(file, ln, tk[1], "a bone id");
        if (std::abs(id) > 1e9) throw Error::at_line(file, ln, "bone id out of range");
        cur.id = static_cast<int>(id);
      } else if (iequals(key, "name")) {
        if (tk.size() != 2) throw Error::at_line(file, ln, "expected 'name <bone name>'");
        cur.name = std::string(tk[1]);
        if (cur.name == "root") throw Error::at_line(file, ln, "a bone may not be named 'root'");
        for (const AsfBone& b : bones)
          if (b.name == cur.name) throw Error::at_line(file, ln, "bone '" + cur.name + "' defined twice");
        cur_has_name = true;
      } else if (iequals(key, "direction")) {
        if (tk.size() != 4) throw Error::at_line(file, ln, "expected 'direction x y z'");
        for (int k = 0; k < 3; ++k) cur.direction[k] = number(file, ln, tk[k + 1], "a direction component");
        cur_has_dir = true;
      } else if (iequals(key, "length")) {
        if (tk.size() != 2) throw Error::at_line(file, ln, "expected 'length <number>'");
        cur.length = number(file, ln, tk[1], "a bone length");
        cur_has_len = true;
      } else if (iequals(key, "axis")) {
        if (tk.size() != 5) throw Error::at_line(file, ln, "expected 'axis ax ay az ORDER'");
        for (int k = 0; k < 3; ++k) cur_axis.v[k] = number(file, ln, tk[k + 1], "an axis angle");
        cur_axis.order = std::string(tk[4]);
        cur_axis.line = ln;
      } else if (iequals(key, "dof")) {
        cur.dofs.clear();
        for (size_t k = 1; k < tk.size(); ++k) {
          AsfDof d;
          if (!parse_dof(tk[k], d))
            throw Error::at_line(file, ln, "expected a dof (rx ry rz tx ty tz l), found '" + std::string(tk[k]) + "'");
          if (d != AsfDof::RX && d != AsfDof::RY && d != AsfDof::RZ)
            throw Error::at_line(file, ln, "bone '" + cur.name + "': dof '" + std::string(tk[k]) +
                                               "' (translation or length) is not supported; only rx ry rz");
          if (std::find(cur.dofs.begin(), cur.dofs.end(), d) != cur.dofs.end())
            throw Error::at_line(file, ln, "dof '" + std::string(tk[k]) + "' repeated");
          cur.dofs.push_back(d);
        }
      } else if (iequals(key, "limits")) {
        // Pairs may continue on the following lines.
        std::vector<double> vals;
        for (size_t k = 1; k < tk.size(); ++k) vals.push_back(number(file, ln, tk[k], "a limit", true));
        const size_t want = 2 * cur.dofs.size();
        while (vals.size() < want && i + 1 < n) {
          std::vector<std::string_view> nx;
          tokens(lines[i + 1], nx, true);
          if (nx.empty() || !(nx[0][0] == '-' || nx[0][0] == '+' || nx[0][0] == '.' ||
                              (nx[0][0] >= '0' && nx[0][0] <= '9') || iequals(nx[0], "inf") || iequals(nx[0], "-inf")))
            break;
          ++i;
          for (auto t : nx) vals.push_back(number(file, static_cast<std::int64_t>(i) + 1, t, "a limit", true));
        }
        if (vals.size() != want)
          throw Error::at_line(file, static_cast<std::int64_t>(i) + 1,
                               "bone '" + cur.name + "': expected " + std::to_string(cur.dofs.size()) +
                                   " limit pairs (one per dof), found " + std::to_string(vals.size()) + " numbers");
        for (size_t k = 0; k + 1 < vals.size(); k += 2) cur.limits.emplace_back(vals[k], vals[k + 1]);
      }
      // Other keys (bodymass, cofmass, ...) carry nothing we use.
    } else if (section == ":hierarchy") {
      if (iequals(tk[0], "begin")) {
        in_hier_block = true;
      } else if (iequals(tk[0], "end")) {
        in_hier_block = false;
      } else {
        hierarchy.push_back(tk);
        hierarchy_lines.push_back(ln);
      }
    }
    // :version, :name, :documentation and unknown sections are skipped.
  }
  const std::int64_t last = static_cast<std::int64_t>(n);
  if (in_bone) throw Error::at_line(file, last, "file ends inside a bone; expected 'end'");
  if (in_hier_block) throw Error::at_line(file, last, "file ends inside :hierarchy; expected 'end'");
  if (!have_root) throw Error::at_line(file, last, "missing :root section");
  if (!have_bonedata) throw Error::at_line(file, last, "missing :bonedata section");
  if (!have_hierarchy) throw Error::at_line(file, last, "missing :hierarchy section");

  const double ang = a.degrees ? deg : 1.0;
  root.C = fixed_axis_matrix(file, root_axis_line ? root_axis_line : root.line, root_axis, root_orientation * ang);
  root.axis_angles = root_orientation * ang;
  root.axis_order = root_axis;
  a.bones.push_back(root);
  for (size_t b = 0; b < bones.size(); ++b) {
    AsfBone& bone = bones[b];
    bone.axis_angles = bone_axes[b].v * ang;
    bone.axis_order = bone_axes[b].order;
    bone.C = fixed_axis_matrix(file, bone_axes[b].line, bone.axis_order, bone.axis_angles);
    for (auto& l : bone.limits) l = {l.first * ang, l.second * ang};
    a.bones.push_back(std::move(bone));
  }
  // Hierarchy.
  std::vector<std::vector<int>> kids(a.bones.size());
  for (size_t h = 0; h < hierarchy.size(); ++h) {
    const std::int64_t ln = hierarchy_lines[h];
    const int p = a.find_bone(hierarchy[h][0]);
    if (p < 0) throw Error::at_line(file, ln, "unknown bone '" + std::string(hierarchy[h][0]) + "' in :hierarchy");
    for (size_t k = 1; k < hierarchy[h].size(); ++k) {
      const int c = a.find_bone(hierarchy[h][k]);
      if (c < 0) throw Error::at_line(file, ln, "unknown bone '" + std::string(hierarchy[h][k]) + "' in :hierarchy");
      if (c == 0) throw Error::at_line(file, ln, "'root' cannot be a child in :hierarchy");
      if (a.bones[c].parent >= 0 || c == p)
        throw Error::at_line(file, ln, "bone '" + a.bones[c].name + "' has two parents in :hierarchy");
      a.bones[c].parent = p;
      kids[p].push_back(c);
    }
  }
  // Depth-first joint order from the root.
  a.bone_joint.assign(a.bones.size(), -1);
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const int b = stack.back();
    stack.pop_back();
    a.bone_joint[b] = static_cast<int>(a.joint_bone.size());
    a.joint_bone.push_back(b);
    for (auto c = kids[b].rbegin(); c != kids[b].rend(); ++c) stack.push_back(*c);
  }
  for (size_t b = 1; b < a.bones.size(); ++b)
    if (a.bone_joint[b] < 0)
      throw Error::at_line(file, a.bones[b].line,
                           "bone '" + a.bones[b].name + "' is not connected to the root in :hierarchy");
  // Conversion.
  a.scale_m_per_unit = 0.0254 / a.length_unit;
  const double s = a.scale_m_per_unit;
  const Mat3 A = a.y_up ? y_up_to_z_up() : Mat3::Identity();
  std::vector<std::string> names;
  for (int b : a.joint_bone) names.push_back(a.bones[b].name);
  const std::vector<std::string> canon = canonical_joint_names(names);
  for (size_t j = 0; j < a.joint_bone.size(); ++j) {
    const AsfBone& bone = a.bones[a.joint_bone[j]];
    Vec3 offset = Vec3::Zero();
    int parent = -1;
    if (bone.parent < 0) {
      offset = A * a.root_position * s;
    } else {
      parent = a.bone_joint[bone.parent];
      if (bone.parent != 0) {
        const AsfBone& pb = a.bones[bone.parent];
        offset = A * (pb.direction * pb.length) * s;
      }
    }
    a.skeleton.add_joint(canon[j], parent, offset);
    if (bone.parent >= 0 && kids[a.joint_bone[j]].empty())
      a.skeleton.set_end_site(static_cast<int>(j), A * (bone.direction * bone.length) * s);
  }
  a.original_names = names;
  return a;
}

Motion asf_rest_motion(const AsfSkeleton& a, double fps) {
  Motion m = Motion::identity(1, a.skeleton.size(), fps);
  const Mat3 A = a.y_up ? y_up_to_z_up() : Mat3::Identity();
  m.root_positions[0] = A * a.root_position * a.scale_m_per_unit;
  return m;
}

Motion read_amc(const std::filesystem::path& path, const AsfSkeleton& skeleton, const AmcReadOptions& options,
                std::vector<std::string>* notes) {
  const std::string text = read_file(path);
  return parse_amc(text, path.string(), skeleton, options, notes);
}

Motion parse_amc(std::string_view text, const std::string& file, const AsfSkeleton& a, const AmcReadOptions& options,
                 std::vector<std::string>* notes) {
  if (!(options.fps > 0)) throw Error("AmcReadOptions::fps must be > 0");
  const int nb = static_cast<int>(a.bones.size());
  const int J = a.skeleton.size();
  std::unordered_map<std::string_view, int> by_name;
  for (int b = 0; b < nb; ++b) by_name.emplace(a.bones[b].name, b);
  std::vector<int> start(nb + 1, 0);
  for (int b = 0; b < nb; ++b) start[b + 1] = start[b] + static_cast<int>(a.bones[b].dofs.size());
  const Mat3 A = a.y_up ? y_up_to_z_up() : Mat3::Identity();
  // Z-up axis quaternions Q_b = A C_b, L_b = Q_b M_b Q_b^-1.
  std::vector<Quat> Q(nb);
  for (int b = 0; b < nb; ++b) Q[b] = Quat(A * a.bones[b].C).normalized();
  bool degrees = a.degrees;

  Motion m;
  m.fps = options.fps;
  m.joints = J;
  std::vector<double> vals(start[nb], 0.0);
  std::vector<char> seen(nb, 0);
  int frame_number = 0;
  bool in_frame = false;
  std::int64_t frame_line = 0;
  const double s = a.scale_m_per_unit;

  auto finish_frame = [&](bool last) {
    for (int b = 0; b < nb; ++b)
      if (!seen[b] && !a.bones[b].dofs.empty()) {
        if (last && options.drop_incomplete_last_frame && m.frames > 0) {
          if (notes)
            notes->push_back(file + ": dropped the incomplete last frame " + std::to_string(frame_number) +
                             " (no line for bone '" + a.bones[b].name + "'; file cut short?)");
          return;
        }
        throw Error::at_line(file, frame_line,
                             "frame " + std::to_string(frame_number) + " has no line for bone '" + a.bones[b].name +
                                 "' (expected " + std::to_string(a.bones[b].dofs.size()) + " values)");
      }
    const double ang = degrees ? kPi / 180.0 : 1.0;
    const size_t base = m.local_rotations.size();
    m.local_rotations.resize(base + J, Quat::Identity());
    Vec3 t = a.root_position;
    for (int b = 0; b < nb; ++b) {
      const AsfBone& bone = a.bones[b];
      Quat M = Quat::Identity();
      bool any = false;
      for (size_t k = 0; k < bone.dofs.size(); ++k) {
        const double v = vals[start[b] + k];
        const AsfDof d = bone.dofs[k];
        if (d == AsfDof::TX || d == AsfDof::TY || d == AsfDof::TZ) {
          t[static_cast<int>(d)] += v;  // root only (checked in parse_asf)
        } else if (d != AsfDof::L) {
          const int axis = static_cast<int>(d) - 3;
          M = Quat(Eigen::AngleAxisd(v * ang, Vec3::Unit(axis))) * M;  // fixed axis: later dofs apply after
          any = true;
        }
      }
      if (any) m.local_rotations[base + a.bone_joint[b]] = (Q[b] * M * Q[b].conjugate()).normalized();
    }
    m.root_positions.push_back(A * t * s);
    ++m.frames;
    std::fill(seen.begin(), seen.end(), 0);
  };

  size_t pos = 0;
  std::int64_t line = 0;
  std::vector<std::string_view> tk;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view ls = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line;
    tokens(ls, tk);
    if (tk.empty() || tk[0][0] == '#') continue;
    if (tk[0][0] == ':') {
      if (iequals(tk[0], ":DEGREES")) degrees = true;
      if (iequals(tk[0], ":RADIANS")) degrees = false;
      continue;
    }
    // A frame number: one integer alone on its line.
    if (tk.size() == 1) {
      int fnum = 0;
      auto r = std::from_chars(tk[0].data(), tk[0].data() + tk[0].size(), fnum);
      if (r.ec == std::errc() && r.ptr == tk[0].data() + tk[0].size()) {
        if (in_frame) {
          finish_frame(false);
          if (static_cast<long long>(fnum) != static_cast<long long>(frame_number) + 1)
            throw Error::at_line(file, line,
                                 "expected frame number " + std::to_string(frame_number + 1) + ", found " +
                                     std::string(tk[0]));
        }
        frame_number = fnum;
        in_frame = true;
        frame_line = line;
        continue;
      }
    }
    auto it = by_name.find(tk[0]);
    if (it == by_name.end())
      throw Error::at_line(file, line,
                           "unknown bone '" + std::string(tk[0]) + "' (not in the ASF skeleton " + a.file +
                               "); expected a frame number or a bone name");
    if (!in_frame)
      throw Error::at_line(file, line, "bone values before the first frame number");
    const int b = it->second;
    const size_t want = a.bones[b].dofs.size();
    if (tk.size() - 1 != want)
      throw Error::at_line(file, line,
                           "bone '" + a.bones[b].name + "': expected " + std::to_string(want) +
                               " values (its dof count), found " + std::to_string(tk.size() - 1));
    if (seen[b]) throw Error::at_line(file, line, "bone '" + a.bones[b].name + "' appears twice in frame " +
                                                     std::to_string(frame_number));
    seen[b] = 1;
    for (size_t k = 0; k < want; ++k) vals[start[b] + k] = number(file, line, tk[k + 1], "a dof value");
  }
  if (in_frame) finish_frame(true);
  if (m.frames == 0) throw Error::at_line(file, std::max<std::int64_t>(line, 1), "no frames in the AMC file");
  return m;
}

MotionFile read_asf_amc(const std::filesystem::path& asf, const std::filesystem::path& amc,
                        const AmcReadOptions& options) {
  AsfSkeleton a = read_asf(asf);
  MotionFile mf;
  if (amc.empty()) {
    mf.format = "asf";
    mf.motion = Motion::identity(0, a.skeleton.size(), options.fps);
  } else {
    mf.format = "asf/amc";
    mf.motion = read_amc(amc, a, options, &mf.notes);
  }
  mf.scale_m_per_unit = a.scale_m_per_unit;
  char buf[128];
  std::snprintf(buf, sizeof buf, "ASF :units length %g: 0.0254/%g m per unit", a.length_unit, a.length_unit);
  mf.scale_reason = buf;
  mf.converted_from_y_up = a.y_up;
  mf.original_names = a.original_names;
  mf.skeleton = std::move(a.skeleton);
  return mf;
}

}  // namespace omc
