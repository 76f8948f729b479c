// C3D writer. See include/openmocap/io/c3d_writer.hpp and docs/FORMATS.md ("## C3D writer").
#include "openmocap/io/c3d_writer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include "openmocap/core/error.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/core/file.hpp"

namespace omc {
namespace {

constexpr std::size_t kBlock = 512;

void put_u16(std::string& out, std::size_t at, unsigned v) {
  out[at] = static_cast<char>(v & 0xFF);
  out[at + 1] = static_cast<char>((v >> 8) & 0xFF);
}
void put_f32(std::string& out, std::size_t at, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  for (int i = 0; i < 4; ++i) out[at + i] = static_cast<char>((u >> (8 * i)) & 0xFF);
}
void append_u16(std::string& out, unsigned v) {
  out.push_back(static_cast<char>(v & 0xFF));
  out.push_back(static_cast<char>((v >> 8) & 0xFF));
}
void append_f32(std::string& out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((u >> (8 * i)) & 0xFF));
}

// --- parameter construction --------------------------------------------------

C3dParameter make_param(std::string name, int type, std::vector<int> dims, std::vector<std::uint8_t> raw,
                        std::string description = {}) {
  C3dParameter p;
  p.name = std::move(name);
  p.type = type;
  p.dims = std::move(dims);
  p.raw = std::move(raw);
  p.description = std::move(description);
  return p;
}

C3dParameter int16_param(std::string name, const std::vector<unsigned>& values, bool scalar) {
  std::vector<std::uint8_t> raw;
  for (unsigned v : values) raw.push_back(static_cast<std::uint8_t>(v & 0xFF)), raw.push_back(static_cast<std::uint8_t>((v >> 8) & 0xFF));
  std::vector<int> dims;
  if (!scalar) dims.push_back(static_cast<int>(values.size()));
  return make_param(std::move(name), 2, dims, raw);
}

C3dParameter float_param(std::string name, const std::vector<float>& values, bool scalar) {
  std::vector<std::uint8_t> raw(values.size() * 4);
  for (std::size_t i = 0; i < values.size(); ++i) std::memcpy(&raw[4 * i], &values[i], 4);  // little-endian hosts only
  std::vector<int> dims;
  if (!scalar) dims.push_back(static_cast<int>(values.size()));
  return make_param(std::move(name), 4, dims, raw);
}

C3dParameter string_param(std::string name, const std::string& s) {
  std::string v = s.substr(0, 255);
  return make_param(std::move(name), -1, {static_cast<int>(v.size())}, std::vector<std::uint8_t>(v.begin(), v.end()));
}

// A 2-D char array: `count` strings padded with spaces to the longest.
C3dParameter strings_param(std::string name, const std::vector<std::string>& values) {
  std::size_t len = 1;
  for (const auto& s : values) len = std::max(len, std::min<std::size_t>(s.size(), 255));
  std::vector<std::uint8_t> raw;
  for (const auto& s : values) {
    std::string v = s.substr(0, len);
    v.resize(len, ' ');
    raw.insert(raw.end(), v.begin(), v.end());
  }
  return make_param(std::move(name), -1, {static_cast<int>(len), static_cast<int>(values.size())}, raw);
}

C3dGroup* find_group(std::vector<C3dGroup>& groups, std::string_view name) {
  for (auto& g : groups)
    if (iequals(g.name, name)) return &g;
  return nullptr;
}

C3dGroup& ensure_group(std::vector<C3dGroup>& groups, const std::string& name, int preferred_id) {
  if (C3dGroup* g = find_group(groups, name)) return *g;
  auto used = [&](int id) { return std::any_of(groups.begin(), groups.end(), [&](const C3dGroup& g) { return g.id == id; }); };
  int id = preferred_id;
  if (used(id))
    for (id = 1; id < 128 && used(id); ++id) {
    }
  if (id >= 128) throw Error(fmt::format("no free C3D group id for group {}", name));
  C3dGroup g;
  g.id = id;
  g.name = name;
  groups.push_back(std::move(g));
  return groups.back();
}

// Replaces the parameter of that name (keeping its description and lock
// flag), or appends it.
void set_param(C3dGroup& g, C3dParameter p) {
  for (auto& q : g.parameters)
    if (iequals(q.name, p.name)) {
      p.name = q.name;
      p.description = q.description;
      p.locked = q.locked;
      q = std::move(p);
      return;
    }
  g.parameters.push_back(std::move(p));
}

C3dParameter* find_param(std::vector<C3dGroup>& groups, std::string_view group, std::string_view name) {
  C3dGroup* g = find_group(groups, group);
  if (!g) return nullptr;
  for (auto& p : g->parameters)
    if (iequals(p.name, name)) return &p;
  return nullptr;
}

// --- analog conversion, mirroring the reader ------------------------------------

struct AnalogConversion {
  double gen_scale = 1.0;
  std::vector<double> scale, offset;
  bool unsigned_format = false;
};

AnalogConversion analog_conversion(const C3dFile& f, int channels) {
  AnalogConversion a;
  a.scale.assign(channels, 1.0);
  a.offset.assign(channels, 0.0);
  if (const C3dParameter* p = f.parameter("ANALOG", "GEN_SCALE"); p && p->type != -1 && p->element_count() > 0)
    a.gen_scale = p->as_doubles()[0];
  if (const C3dParameter* fm = f.parameter("ANALOG", "FORMAT"); fm && fm->type == -1) {
    auto s = fm->as_strings();
    a.unsigned_format = !s.empty() && iequals(s[0], "UNSIGNED");
  }
  if (const C3dParameter* sc = f.parameter("ANALOG", "SCALE"); sc && sc->type != -1) {
    auto v = sc->as_doubles();
    for (int c = 0; c < channels && c < static_cast<int>(v.size()); ++c) a.scale[c] = v[c];
  }
  if (const C3dParameter* of = f.parameter("ANALOG", "OFFSET"); of && of->type != -1) {
    if (a.unsigned_format && of->type == 2) {
      auto v = of->as_uints();
      for (int c = 0; c < channels && c < static_cast<int>(v.size()); ++c) a.offset[c] = v[c];
    } else {
      auto v = of->as_doubles();
      for (int c = 0; c < channels && c < static_cast<int>(v.size()); ++c) a.offset[c] = v[c];
    }
  }
  return a;
}

// The raw value the reader turns into `value`: the inverse, then whichever of
// it, its float neighbours and the nearest whole number (integer-stored
// originals) reads back exactly as `value`, so that the round trip is exact.
double analog_raw(float value, const AnalogConversion& a, int c, bool float_storage) {
  const double k = a.gen_scale * a.scale[c];
  if (k == 0.0 || !std::isfinite(k)) return a.offset[c];
  const double raw = static_cast<double>(value) / k + a.offset[c];
  auto reads_back = [&](double r) {
    return static_cast<float>((r - a.offset[c]) * a.gen_scale * a.scale[c]) == value;
  };
  const double whole = std::round(raw);
  if (reads_back(whole)) return whole;
  if (!float_storage) return raw;
  const float fr = static_cast<float>(raw);
  for (float cand : {fr, std::nextafter(fr, INFINITY), std::nextafter(fr, -INFINITY)})
    if (reads_back(cand)) return cand;
  return fr;
}

// --- parameter section -----------------------------------------------------------

void append_name(std::string& out, const std::string& name, bool locked, int id, const std::string& what) {
  if (name.empty() || name.size() > 127) throw Error(fmt::format("C3D {} name '{}' must have 1 to 127 characters", what, name));
  const int n = static_cast<int>(name.size());
  out.push_back(static_cast<char>(static_cast<std::int8_t>(locked ? -n : n)));
  out.push_back(static_cast<char>(static_cast<std::int8_t>(id)));
  out += name;
}

// Appends the record; returns the offset of its next-record word so the
// caller can zero it for the last record.
std::size_t append_group(std::string& out, const C3dGroup& g) {
  if (g.id < 1 || g.id > 127) throw Error(fmt::format("C3D group {} has id {} (expected 1..127)", g.name, g.id));
  append_name(out, g.name, g.locked, -g.id, "group");
  const std::string d = g.description.substr(0, 255);
  const std::size_t at = out.size();
  append_u16(out, static_cast<unsigned>(3 + d.size()));
  out.push_back(static_cast<char>(d.size()));
  out += d;
  return at;
}

std::size_t append_parameter(std::string& out, const C3dParameter& p, int group_id, const std::string& group_name,
                             std::size_t* data_at) {
  const std::string full = group_name + ":" + p.name;
  if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4)
    throw Error(fmt::format("C3D parameter {} has type {}", full, p.type));
  if (p.dims.size() > 7) throw Error(fmt::format("C3D parameter {} has {} dimensions (at most 7)", full, p.dims.size()));
  std::size_t count = 1;
  for (int d : p.dims) {
    if (d < 0 || d > 255) throw Error(fmt::format("C3D parameter {} has a dimension of {} (0..255)", full, d));
    count *= static_cast<std::size_t>(d);
  }
  const std::size_t nbytes = count * static_cast<std::size_t>(std::abs(p.type));
  if (nbytes != p.raw.size())
    throw Error(fmt::format("C3D parameter {}: {} data bytes for dimensions holding {}", full, p.raw.size(), nbytes));
  const std::string d = p.description.substr(0, 255);
  const std::size_t next = 2 + 1 + 1 + p.dims.size() + nbytes + 1 + d.size();
  if (next > 32767) throw Error(fmt::format("C3D parameter {} is too large for a parameter record ({} bytes)", full, next));
  append_name(out, p.name, p.locked, group_id, "parameter");
  const std::size_t at = out.size();
  append_u16(out, static_cast<unsigned>(next));
  out.push_back(static_cast<char>(static_cast<std::int8_t>(p.type)));
  out.push_back(static_cast<char>(p.dims.size()));
  for (int dim : p.dims) out.push_back(static_cast<char>(dim));
  if (data_at) *data_at = out.size();
  out.append(reinterpret_cast<const char*>(p.raw.data()), p.raw.size());
  out.push_back(static_cast<char>(d.size()));
  out += d;
  return at;
}

void check_sizes(const C3dFile& f) {
  if (f.point_count < 0 || f.point_count > 65535)
    throw Error::in_file(f.name, fmt::format("{} points per frame (a C3D holds at most 65535)", f.point_count));
  if (f.frames < 0) throw Error::in_file(f.name, fmt::format("{} frames", f.frames));
  const std::size_t n = static_cast<std::size_t>(f.frames) * static_cast<std::size_t>(f.point_count);
  if (f.points.size() != n || f.residuals.size() != n || (!f.camera_masks.empty() && f.camera_masks.size() != n))
    throw Error::in_file(f.name, fmt::format("point arrays hold {} / {} / {} samples; {} frames x {} points need {}",
                                             f.points.size(), f.residuals.size(), f.camera_masks.size(), f.frames,
                                             f.point_count, n));
  if (f.analog_channels < 0 || f.analog_samples_per_frame < 1)
    throw Error::in_file(f.name, fmt::format("{} analog channels with {} samples per frame", f.analog_channels,
                                             f.analog_samples_per_frame));
  const std::size_t na = static_cast<std::size_t>(f.frames) * f.analog_samples_per_frame * f.analog_channels;
  if (f.analogs.size() != na)
    throw Error::in_file(f.name, fmt::format("{} analog values; {} frames x {} samples x {} channels need {}",
                                             f.analogs.size(), f.frames, f.analog_samples_per_frame,
                                             f.analog_channels, na));
  if (static_cast<std::size_t>(f.analog_channels) * f.analog_samples_per_frame > 65535)
    throw Error::in_file(f.name, "more than 65535 analog values per frame");
  if (!std::isfinite(f.point_rate) || f.point_rate < 0)
    throw Error::in_file(f.name, fmt::format("point rate {} is not a non-negative number", f.point_rate));
}

// |POINT:SCALE| as the writer stores it: also the residual resolution.
double residual_step(double point_scale) {
  const double s = std::fabs(point_scale);
  return s > 0 && std::isfinite(s) ? s : 1.0;
}

Eigen::Vector3f to_units(const Eigen::Vector3f& metres, double unit, const std::string& label, int frame) {
  const Eigen::Vector3f p = (metres.cast<double>() / unit).cast<float>();
  if (!p.allFinite())
    throw Error(fmt::format("marker {} frame {}: position {} {} {} m does not fit a float in the C3D units", label,
                            frame, metres.x(), metres.y(), metres.z()));
  return p;
}

}  // namespace

std::string format_c3d(const C3dFile& f, const C3dWriteOptions& options) {
  check_sizes(f);
  const int P = f.point_count;
  const int C = f.analog_channels;
  const int S = C > 0 ? f.analog_samples_per_frame : 1;
  const std::int64_t F = f.frames;
  const std::int64_t first = std::max(0, f.first_frame);
  const std::int64_t last = F > 0 ? first + F - 1 : first - 1;

  // Output scale: the original's magnitude keeps residual bytes exact.
  double scale = residual_step(f.point_scale);
  if (!options.float_storage && !(std::fabs(f.point_scale) > 0 && std::isfinite(f.point_scale))) {
    float mx = 0;
    for (const auto& p : f.points)
      if (p.allFinite()) mx = std::max(mx, p.cwiseAbs().maxCoeff());
    scale = mx > 0 ? mx / 32000.0 : 1.0;
  }
  const float stored_scale = static_cast<float>(options.float_storage ? -scale : scale);

  // --- parameters, with the layout fields rewritten
  std::vector<C3dGroup> groups = f.groups;
  // Groups are created first: later push_backs would move the ones we hold.
  ensure_group(groups, "POINT", 1);
  const bool analog_group = C > 0 || find_group(groups, "ANALOG");
  if (analog_group) ensure_group(groups, "ANALOG", 2);
  const bool want_fields = first > 65535 || last > 65535 || find_param(groups, "TRIAL", "ACTUAL_START_FIELD") ||
                           find_param(groups, "TRIAL", "ACTUAL_END_FIELD");
  if (want_fields) ensure_group(groups, "TRIAL", 3);

  C3dGroup& point = *find_group(groups, "POINT");
  set_param(point, int16_param("USED", {static_cast<unsigned>(P)}, true));
  if (F <= 65535)
    set_param(point, int16_param("FRAMES", {static_cast<unsigned>(F)}, true));
  else  // the 16-bit field overflows: a float, as ezc3d writes it and our reader takes it
    set_param(point, float_param("FRAMES", {static_cast<float>(F)}, true));
  set_param(point, float_param("SCALE", {stored_scale}, true));
  set_param(point, int16_param("DATA_START", {0}, true));
  set_param(point, float_param("RATE", {static_cast<float>(f.point_rate)}, true));
  if (analog_group) {
    C3dGroup& analog = *find_group(groups, "ANALOG");
    set_param(analog, int16_param("USED", {static_cast<unsigned>(C)}, true));
    if (C > 0 || find_param(groups, "ANALOG", "RATE"))
      set_param(analog, float_param("RATE", {static_cast<float>(f.analog_rate)}, true));
  }
  if (want_fields) {
    C3dGroup& trial = *find_group(groups, "TRIAL");
    auto words = [](std::int64_t v) {
      return std::vector<unsigned>{static_cast<unsigned>(v & 0xFFFF), static_cast<unsigned>((v >> 16) & 0xFFFF)};
    };
    // No frames: an end before the start, which the reader ignores.
    const std::int64_t start = F > 0 ? first : std::max<std::int64_t>(first, 1);
    set_param(trial, int16_param("ACTUAL_START_FIELD", words(start), false));
    set_param(trial, int16_param("ACTUAL_END_FIELD", words(F > 0 ? last : start - 1), false));
  }
  const C3dGroup* point_group = find_group(groups, "POINT");

  std::string params(4, '\0');
  params[0] = 1;
  params[1] = 0x50;
  params[3] = 84;  // Intel
  std::size_t last_next = 0, data_start_at = 0;
  for (const C3dGroup& g : groups) {
    last_next = append_group(params, g);
    for (const C3dParameter& p : g.parameters) {
      std::size_t at = 0;
      last_next = append_parameter(params, p, g.id, g.name, &at);
      if (&g == point_group && iequals(p.name, "DATA_START")) data_start_at = at;
    }
  }
  put_u16(params, last_next, 0);  // the last record ends the section
  const std::size_t nblocks = std::max<std::size_t>(1, (params.size() + kBlock - 1) / kBlock);
  if (nblocks > 255)
    throw Error::in_file(f.name, fmt::format("the parameter section needs {} blocks (a C3D allows 255)", nblocks));
  params.resize(nblocks * kBlock, '\0');
  params[2] = static_cast<char>(nblocks);
  const unsigned data_block = static_cast<unsigned>(2 + nblocks);
  put_u16(params, data_start_at, data_block);

  // --- header
  std::string out(kBlock, '\0');
  out[0] = 2;
  out[1] = 0x50;
  put_u16(out, 2, static_cast<unsigned>(P));
  put_u16(out, 4, static_cast<unsigned>(C * S));
  const std::int64_t hfirst = F > 0 ? std::min<std::int64_t>(first, 65535) : std::max<std::int64_t>(first, 1);
  const std::int64_t hlast = F > 0 ? std::min<std::int64_t>(last, 65535) : hfirst - 1;
  put_u16(out, 6, static_cast<unsigned>(hfirst));
  put_u16(out, 8, static_cast<unsigned>(std::max<std::int64_t>(hlast, 0)));
  put_u16(out, 10, static_cast<unsigned>(std::clamp(f.header.max_interpolation_gap, 0, 65535)));
  put_f32(out, 12, stored_scale);
  put_u16(out, 16, data_block);
  put_u16(out, 18, static_cast<unsigned>(C > 0 ? S : 0));
  put_f32(out, 20, static_cast<float>(f.point_rate));
  const int nev = static_cast<int>(std::min<std::size_t>(f.events.size(), 18));
  put_u16(out, 298, nev > 0 ? 12345u : static_cast<unsigned>(f.header.four_char_events_key & 0xFFFF));
  put_u16(out, 300, static_cast<unsigned>(nev));
  for (int i = 0; i < nev; ++i) {
    put_f32(out, 304 + 4 * i, static_cast<float>(f.events[i].time_s));
    out[376 + i] = f.events[i].display ? 1 : 0;
    std::string lab = f.events[i].label.substr(0, 4);
    lab.resize(4, ' ');
    out.replace(396 + 4 * i, 4, lab);
  }
  out += params;

  // --- data
  const AnalogConversion conv = analog_conversion(f, C);
  const double step = scale;
  auto residual_word = [&](std::size_t k) -> int {
    const float r = f.residuals[k];
    if (!(r >= 0)) return -1;  // NaN and negative: invalid
    const int byte = static_cast<int>(std::clamp(std::round(r / step), 0.0, 255.0));
    const int mask = f.camera_masks.empty() ? 0 : (f.camera_masks[k] & 0x7F);
    return (mask << 8) | byte;
  };
  auto fail_int16 = [&](std::int64_t fr, const std::string& what, double v) {
    throw Error::in_file(f.name, fmt::format("frame {}: {} value {} does not fit integer C3D storage at scale {}; "
                                             "write float storage",
                                             fr, what, v, scale));
  };
  const std::size_t W = options.float_storage ? 4 : 2;
  out.reserve(out.size() + static_cast<std::size_t>(F) * (P * 4 + C * S) * W + kBlock);
  for (std::int64_t fr = 0; fr < F; ++fr) {
    for (int p = 0; p < P; ++p) {
      const std::size_t k = static_cast<std::size_t>(fr) * P + p;
      const int w = residual_word(k);
      const Eigen::Vector3f x = w < 0 ? Eigen::Vector3f::Zero() : f.points[k];
      if (options.float_storage) {
        append_f32(out, x.x()), append_f32(out, x.y()), append_f32(out, x.z());
        append_f32(out, static_cast<float>(w));
      } else {
        for (int c = 0; c < 3; ++c) {
          const double q = std::round(x[c] / scale);
          if (!(q >= -32768 && q <= 32767)) fail_int16(fr, "point coordinate", x[c]);
          append_u16(out, static_cast<unsigned>(static_cast<std::int16_t>(q)) & 0xFFFF);
        }
        append_u16(out, static_cast<unsigned>(static_cast<std::int16_t>(w)) & 0xFFFF);
      }
    }
    for (int s = 0; s < S && C > 0; ++s)
      for (int c = 0; c < C; ++c) {
        const float v = f.analogs[(static_cast<std::size_t>(fr) * S + s) * C + c];
        const double raw = analog_raw(v, conv, c, options.float_storage);
        if (options.float_storage) {
          append_f32(out, static_cast<float>(raw));
        } else {
          const double q = std::round(raw);
          const double lo = conv.unsigned_format ? 0 : -32768, hi = conv.unsigned_format ? 65535 : 32767;
          if (!(q >= lo && q <= hi)) fail_int16(fr, "analog", v);
          append_u16(out, static_cast<unsigned>(static_cast<std::int64_t>(q)) & 0xFFFF);
        }
      }
  }
  out.resize((out.size() + kBlock - 1) / kBlock * kBlock, '\0');
  return out;
}

void write_c3d(const std::filesystem::path& path, const C3dFile& file, const C3dWriteOptions& options) {
  std::string bytes;
  try {
    bytes = format_c3d(file, options);
  } catch (const Error& e) {
    throw Error::in_file(path.string(), e.message());
  }
  write_file_atomic(path, bytes);
}

C3dFile c3d_with_markers(const C3dFile* original, const MarkerSequence& m, const std::vector<std::uint8_t>& filled,
                         const C3dFromMarkersOptions& options) {
  const std::size_t K = m.labels.size();
  const std::size_t n = static_cast<std::size_t>(std::max(0, m.frames)) * K;
  if (m.frames < 0 || m.positions.size() != n || m.visible.size() != n)
    throw Error(fmt::format("marker sequence holds {} positions and {} flags for {} frames x {} markers",
                            m.positions.size(), m.visible.size(), m.frames, K));
  if (!filled.empty() && filled.size() != n)
    throw Error(fmt::format("{} filled flags for {} samples", filled.size(), n));
  const bool have_res = m.residual.size() == n;
  auto present = [&](std::size_t i) { return m.visible[i] != 0 || (!filled.empty() && filled[i] != 0); };
  auto is_filled = [&](std::size_t i) { return !filled.empty() && filled[i] != 0; };
  for (std::size_t i = 0; i < n; ++i)
    if (present(i) && !m.positions[i].allFinite())
      throw Error(fmt::format("marker {} frame {}: position is not finite", m.labels[i % K], i / K));

  if (original) {
    C3dFile f = *original;
    const double unit = c3d_metres_per_unit(f);
    if (m.frames != f.frames)
      throw Error::in_file(f.name, fmt::format("the markers have {} frames but the C3D has {}", m.frames, f.frames));
    const std::size_t P = static_cast<std::size_t>(f.point_count);
    if (f.camera_masks.size() != f.points.size()) f.camera_masks.assign(f.points.size(), 0);
    const double step = residual_step(f.point_scale);
    // The j-th point with a label takes the j-th marker with that label.
    std::vector<char> taken(K, 0);
    for (std::size_t p = 0; p < P && p < f.point_labels.size(); ++p) {
      if (!f.point_types.empty() && f.point_types[p] != C3dPointType::Marker) continue;
      std::size_t k = 0;
      while (k < K && (taken[k] || m.labels[k] != f.point_labels[p])) ++k;
      if (k == K) continue;
      taken[k] = 1;
      for (int fr = 0; fr < f.frames; ++fr) {
        const std::size_t o = static_cast<std::size_t>(fr) * P + p;
        const std::size_t i = static_cast<std::size_t>(fr) * K + k;
        if (!present(i)) {
          f.points[o] = Eigen::Vector3f::Zero();
          f.residuals[o] = -1.0f;
          f.camera_masks[o] = 0;
          continue;
        }
        const bool was_valid = f.residuals[o] >= 0 && !(f.points[o].array() == 0.0f).all();
        // An unchanged sample keeps its exact file value (metres -> units is not exact in float).
        const bool unchanged = was_valid && (f.points[o].cast<double>() * unit).cast<float>() == m.positions[i];
        if (!unchanged) f.points[o] = to_units(m.positions[i], unit, m.labels[k], fr);
        if (is_filled(i)) {
          f.residuals[o] = 0.0f;
          f.camera_masks[o] = 0;
        } else if (!was_valid) {
          const double r = have_res && m.residual[i] >= 0 ? m.residual[i] / unit : 0.0;
          f.residuals[o] = static_cast<float>(std::max(r, step));
          f.camera_masks[o] = 0;
        }
      }
    }
    return f;
  }

  const std::optional<double> parsed_unit = parse_length_unit(options.units);
  if (!parsed_unit) throw Error(fmt::format("C3D units '{}' (expected mm, cm, dm, m or in)", options.units));
  const double unit = *parsed_unit;
  if (!(m.fps > 0) || !std::isfinite(m.fps)) throw Error(fmt::format("marker rate {} Hz is not positive", m.fps));
  if (!(options.scale != 0) || !std::isfinite(options.scale))
    throw Error(fmt::format("C3D scale {} must be a non-zero number", options.scale));
  if (K > 65535) throw Error(fmt::format("{} markers (a C3D holds at most 65535 points)", K));
  C3dFile f;
  f.name = m.source_format.empty() ? "markers" : m.source_format;
  f.frames = f.frames_claimed = m.frames;
  f.first_frame = 1;
  f.last_frame = m.frames;
  f.point_rate = m.fps;
  f.analog_rate = m.fps;
  f.point_count = static_cast<int>(K);
  f.point_scale = options.scale;
  f.float_storage = options.scale < 0;
  f.point_labels = m.labels;
  f.point_descriptions.assign(K, "");
  f.point_units = options.units;
  f.point_types.assign(K, C3dPointType::Marker);
  f.header.key = 0x50;
  f.header.first_block_parameters = 2;
  const double step = residual_step(options.scale);
  f.points.assign(n, Eigen::Vector3f::Zero());
  f.residuals.assign(n, -1.0f);
  f.camera_masks.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!present(i)) continue;
    f.points[i] = to_units(m.positions[i], unit, m.labels[i % K], static_cast<int>(i / K));
    if (is_filled(i)) {
      f.residuals[i] = 0.0f;
    } else {
      const double r = have_res && m.residual[i] >= 0 ? m.residual[i] / unit : 0.0;
      f.residuals[i] = static_cast<float>(std::max(r, step));
    }
  }

  C3dGroup point;
  point.id = 1;
  point.name = "POINT";
  point.description = "3-D point parameters";
  point.parameters.push_back(int16_param("USED", {static_cast<unsigned>(K)}, true));
  point.parameters.push_back(float_param("SCALE", {static_cast<float>(options.scale)}, true));
  point.parameters.push_back(float_param("RATE", {static_cast<float>(m.fps)}, true));
  point.parameters.push_back(int16_param("FRAMES", {static_cast<unsigned>(std::min(m.frames, 65535))}, true));
  point.parameters.push_back(int16_param("DATA_START", {0}, true));
  point.parameters.push_back(string_param("UNITS", options.units));
  // More than 255 labels (or more than a parameter record holds) continue in
  // LABELS2, LABELS3, ... (as the reader and ezc3d read them).
  std::size_t longest = 1;
  for (const auto& l : m.labels) longest = std::max(longest, std::min<std::size_t>(l.size(), 255));
  const std::size_t chunk = std::min<std::size_t>(255, 32000 / longest);
  for (std::size_t start = 0, part = 1; start < K || part == 1; start += chunk, ++part) {
    const std::size_t end = std::min(K, start + chunk);
    std::vector<std::string> labs(m.labels.begin() + start, m.labels.begin() + end);
    std::vector<std::string> descs(end - start, "");
    const std::string suffix = part == 1 ? "" : std::to_string(part);
    point.parameters.push_back(strings_param("LABELS" + suffix, labs));
    point.parameters.push_back(strings_param("DESCRIPTIONS" + suffix, descs));
    if (end >= K) break;
  }
  C3dGroup analog;
  analog.id = 2;
  analog.name = "ANALOG";
  analog.description = "Analog data parameters";
  analog.parameters.push_back(int16_param("USED", {0}, true));
  analog.parameters.push_back(float_param("RATE", {static_cast<float>(m.fps)}, true));
  analog.parameters.push_back(float_param("GEN_SCALE", {1.0f}, true));
  analog.parameters.push_back(float_param("SCALE", {}, false));
  analog.parameters.push_back(int16_param("OFFSET", {}, false));
  analog.parameters.push_back(strings_param("LABELS", {}));
  analog.parameters.push_back(strings_param("DESCRIPTIONS", {}));
  analog.parameters.push_back(strings_param("UNITS", {}));
  C3dGroup trial;
  trial.id = 3;
  trial.name = "TRIAL";
  trial.description = "Trial information";
  const auto words = [](std::int64_t v) {
    return std::vector<unsigned>{static_cast<unsigned>(v & 0xFFFF), static_cast<unsigned>((v >> 16) & 0xFFFF)};
  };
  trial.parameters.push_back(int16_param("ACTUAL_START_FIELD", words(1), false));
  trial.parameters.push_back(int16_param("ACTUAL_END_FIELD", words(m.frames), false));  // rewritten by the writer
  trial.parameters.push_back(float_param("CAMERA_RATE", {static_cast<float>(m.fps)}, true));
  f.groups = {std::move(point), std::move(analog), std::move(trial)};
  return f;
}

}  // namespace omc
