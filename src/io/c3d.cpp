// C3D reader. See include/openmocap/io/c3d.hpp and docs/FORMATS.md ("## C3D").
#include "openmocap/io/c3d.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "openmocap/core/error.hpp"
#include "openmocap/core/text.hpp"
#include "openmocap/core/file.hpp"

namespace omc {
namespace {

constexpr std::int64_t kBlock = 512;

std::string rtrim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0' || s.back() == '\t' || s.back() == '\r' ||
                        s.back() == '\n'))
    s.pop_back();
  return s;
}

// A plausible C3D group or parameter name. The spec asks for A-Z 0-9 _, but
// real writers use lower case, spaces and '-' ("Pelvis Width", "ALt-Colour"),
// so any printable ASCII is accepted; a control character or a byte >= 0x7F
// marks a record that is not a name at all (c3d.org sample18's bogus group).
bool valid_name(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u > 0x7E) return false;
  }
  return s.front() != ' ';
}

float intel_float(const std::uint8_t* p) {
  std::uint32_t u = static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
                    (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

void put_intel_float(float f, std::uint8_t* p) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  p[0] = static_cast<std::uint8_t>(u);
  p[1] = static_cast<std::uint8_t>(u >> 8);
  p[2] = static_cast<std::uint8_t>(u >> 16);
  p[3] = static_cast<std::uint8_t>(u >> 24);
}

class Reader {
 public:
  Reader(std::string_view bytes, const std::string& name) : bytes_(bytes), name_(name) {}

  std::int64_t size() const { return static_cast<std::int64_t>(bytes_.size()); }
  const std::string& name() const { return name_; }
  C3dProcessor processor = C3dProcessor::Intel;

  [[noreturn]] void fail(std::int64_t offset, const std::string& msg) const {
    throw Error::at_offset(name_, offset, msg);
  }
  void need(std::int64_t offset, std::int64_t n, const char* what) const {
    if (offset < 0 || n < 0 || offset > size() || n > size() - offset)
      fail(offset, fmt::format("unexpected end of file: expected {} ({} bytes) but the file has {} bytes",
                               what, n, size()));
  }
  const std::uint8_t* ptr(std::int64_t offset) const {
    return reinterpret_cast<const std::uint8_t*>(bytes_.data()) + offset;
  }
  std::uint8_t u8(std::int64_t off, const char* what) const {
    need(off, 1, what);
    return *ptr(off);
  }
  std::int8_t i8(std::int64_t off, const char* what) const { return static_cast<std::int8_t>(u8(off, what)); }
  std::uint16_t u16(std::int64_t off, const char* what) const {
    need(off, 2, what);
    return u16_unchecked(off);
  }
  std::int16_t i16(std::int64_t off, const char* what) const { return static_cast<std::int16_t>(u16(off, what)); }
  float f32(std::int64_t off, const char* what) const {
    need(off, 4, what);
    return f32_unchecked(off);
  }
  std::string str(std::int64_t off, std::int64_t n, const char* what) const {
    need(off, n, what);
    return std::string(bytes_.substr(static_cast<std::size_t>(off), static_cast<std::size_t>(n)));
  }

  std::uint16_t u16_unchecked(std::int64_t off) const {
    const std::uint8_t* p = ptr(off);
    if (processor == C3dProcessor::MIPS) return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
  }
  float f32_unchecked(std::int64_t off) const {
    const std::uint8_t* p = ptr(off);
    std::uint8_t q[4];
    switch (processor) {
      case C3dProcessor::Intel:
        return intel_float(p);
      case C3dProcessor::MIPS:
        q[0] = p[3], q[1] = p[2], q[2] = p[1], q[3] = p[0];
        return intel_float(q);
      case C3dProcessor::DEC: {
        // VAX F-float: 16-bit words swapped, exponent bias 128 with the
        // hidden bit at 0.1: after the word swap the IEEE bit pattern is 4x
        // the value (ezc3d/BTK). Exponent 0 is zero.
        q[0] = p[2], q[1] = p[3], q[2] = p[0], q[3] = p[1];
        const std::uint32_t exponent = ((static_cast<std::uint32_t>(q[3]) & 0x7F) << 1) | (q[2] >> 7);
        if (exponent == 0) return 0.0f;
        return intel_float(q) / 4.0f;
      }
    }
    return 0.0f;
  }

 private:
  std::string_view bytes_;
  std::string name_;
};

// The description length byte at `at`, clipped so that the description ends
// where the next record begins (BTK trusts the next-record offset; files such
// as BTK's badParameterOffset sample have descriptions that overrun it).
int clip_description(const Reader& r, std::int64_t at, std::int16_t next, std::int64_t offpos) {
  int dlen = r.u8(at, "description length");
  if (next > 0) {
    const std::int64_t room = offpos + next - (at + 1);
    if (room < dlen) dlen = static_cast<int>(std::max<std::int64_t>(0, room));
  }
  return dlen;
}

struct RawParam {
  int group_id;
  C3dParameter param;
};

std::size_t product(const std::vector<int>& dims) {
  std::size_t n = 1;
  for (int d : dims) n *= static_cast<std::size_t>(d);
  return n;
}

void parse_parameters(Reader& r, C3dFile& out) {
  const std::int64_t pstart = (static_cast<std::int64_t>(out.header.first_block_parameters) - 1) * kBlock;
  // The declared number of parameter blocks is often wrong (BTK's
  // parameterOverflow and Dance samples run past it): the section is taken to
  // end at the declared end or at the header's data block, whichever is
  // later, and never past the file. A record chain that leaves the section
  // ends it (c3d.org's SGI sample02 has a junk offset in its last record).
  std::int64_t limit = pstart + static_cast<std::int64_t>(out.parameter_blocks) * kBlock;
  const std::int64_t data_at = (static_cast<std::int64_t>(out.header.data_start_block) - 1) * kBlock;
  if (data_at > limit) limit = data_at;
  if (limit > r.size() || limit <= pstart + 4) limit = r.size();
  std::vector<C3dGroup> groups;
  std::vector<RawParam> params;
  std::int64_t pos = pstart + 4;
  int records = 0;
  while (true) {
    if (pos + 2 > limit) {
      out.warnings.push_back(fmt::format("parameter section ends at byte {} without a terminator", pos));
      break;
    }
    const std::int8_t nlen_raw = r.i8(pos, "parameter name length");
    const std::int8_t id = r.i8(pos + 1, "group id");
    if (nlen_raw == 0 || id == 0) break;  // end of section
    const bool locked = nlen_raw < 0;
    const int nlen = std::abs(static_cast<int>(nlen_raw));
    std::string name = r.str(pos + 2, nlen, "parameter name");
    if (!valid_name(name))
      r.fail(pos, fmt::format("invalid {} name in the parameter section (id {}): expected printable ASCII "
                              "characters",
                              id < 0 ? "group" : "parameter", static_cast<int>(id)));
    const std::int64_t offpos = pos + 2 + nlen;
    const std::int16_t next = r.i16(offpos, "offset to the next parameter record");
    std::int64_t end_of_record = 0;
    if (id < 0) {
      C3dGroup g;
      g.id = -static_cast<int>(id);
      g.name = name;
      g.locked = locked;
      const int dlen = clip_description(r, offpos + 2, next, offpos);
      g.description = rtrim(r.str(offpos + 3, dlen, "group description"));
      end_of_record = offpos + 3 + dlen;
      groups.push_back(std::move(g));
    } else {
      C3dParameter p;
      p.name = name;
      p.locked = locked;
      p.offset = pos;
      p.type = r.i8(offpos + 2, "parameter type");
      if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4)
        r.fail(offpos + 2, fmt::format("parameter {}: type {} is not one of -1 (char), 1 (byte), 2 (int16), "
                                       "4 (float)",
                                       name, p.type));
      const int ndims = r.u8(offpos + 3, "parameter dimension count");
      if (ndims > 7)
        r.fail(offpos + 3, fmt::format("parameter {}: {} dimensions (at most 7 expected)", name, ndims));
      for (int d = 0; d < ndims; ++d) p.dims.push_back(r.u8(offpos + 4 + d, "parameter dimension"));
      const std::int64_t data = offpos + 4 + ndims;
      const std::int64_t width = std::abs(p.type);
      std::int64_t nbytes = width * static_cast<std::int64_t>(product(p.dims));
      std::int64_t nbytes_fit = nbytes;
      if (next > 0 && data + nbytes > offpos + next) {
        // Dimensions larger than the record (BTK's badParameterOffset
        // sample): the last dimension is cut to what the record holds.
        const std::int64_t room = offpos + next - data - 1;
        // A scalar (no dimensions) has no last dimension to cut.
        const std::int64_t inner =
            p.dims.empty() ? 0
                           : width * static_cast<std::int64_t>(product(std::vector<int>(p.dims.begin(), p.dims.end() - 1)));
        if (room < 0 || inner == 0)
          r.fail(data, fmt::format("parameter {}: its {} data bytes run past the next record (offset {})", name,
                                   nbytes, next));
        p.dims.back() = static_cast<int>(room / inner);
        nbytes_fit = inner * p.dims.back();
        out.warnings.push_back(fmt::format("parameter {} at byte {}: dimensions cut to fit the record", name, pos));
      }
      nbytes = nbytes_fit;
      r.need(data, nbytes, "parameter data");
      p.raw.resize(static_cast<std::size_t>(nbytes));
      if (nbytes == 0) {
      } else if (width == 1 || r.processor == C3dProcessor::Intel) {
        std::memcpy(p.raw.data(), r.ptr(data), static_cast<std::size_t>(nbytes));
      } else if (width == 2) {
        for (std::int64_t i = 0; i < nbytes; i += 2) {
          const std::uint16_t v = r.u16_unchecked(data + i);
          p.raw[i] = static_cast<std::uint8_t>(v);
          p.raw[i + 1] = static_cast<std::uint8_t>(v >> 8);
        }
      } else {
        for (std::int64_t i = 0; i < nbytes; i += 4) put_intel_float(r.f32_unchecked(data + i), &p.raw[i]);
      }
      const int dlen = clip_description(r, data + nbytes, next, offpos);
      p.description = rtrim(r.str(data + nbytes + 1, dlen, "parameter description"));
      end_of_record = data + nbytes + 1 + dlen;
      params.push_back({static_cast<int>(id), std::move(p)});
    }
    ++records;
    if (next == 0) break;  // last record
    const std::int64_t next_pos = offpos + next;
    (void)end_of_record;
    if (next < 0)  // a pointer backwards: no progress, not a parameter chain
      r.fail(offpos, fmt::format("{} {}: offset to the next record is {} (expected a forward offset or 0)",
                                 id < 0 ? "group" : "parameter", name, next));
    if (next_pos + 2 > limit) {
      if (next_pos < limit || next_pos > limit)
        out.warnings.push_back(fmt::format("{} {} at byte {}: next record offset leaves the parameter section; "
                                           "taken as its last record",
                                           id < 0 ? "group" : "parameter", name, pos));
      break;
    }
    pos = next_pos;
  }
  if (records == 0) out.warnings.push_back("the parameter section is empty");
  // Attach parameters to groups (parameters may precede their group).
  for (auto& rp : params) {
    auto it = std::find_if(groups.begin(), groups.end(), [&](const C3dGroup& g) { return g.id == rp.group_id; });
    if (it == groups.end()) {
      out.warnings.push_back(
          fmt::format("parameter {} belongs to group id {}, which is not defined; dropped", rp.param.name, rp.group_id));
      continue;
    }
    it->parameters.push_back(std::move(rp.param));
  }
  out.groups = std::move(groups);
}

void parse_header(Reader& r, C3dFile& out) {
  C3dHeader& h = out.header;
  h.first_block_parameters = r.u8(0, "first parameter block");
  h.key = r.u8(1, "header key");
  h.point_count = r.u16(2, "point count");
  h.analog_values_per_frame = r.u16(4, "analog values per frame");
  h.first_frame = r.u16(6, "first frame");
  h.last_frame = r.u16(8, "last frame");
  h.max_interpolation_gap = r.u16(10, "maximum interpolation gap");
  h.scale = r.f32(12, "scale factor");
  h.data_start_block = r.u16(16, "data start block");
  h.analog_samples_per_frame = r.u16(18, "analog samples per frame");
  h.frame_rate = r.f32(20, "frame rate");
  h.label_range_key = r.u16(294, "label/range key");
  h.label_range_block = r.u16(296, "label/range block");
  h.four_char_events_key = r.u16(298, "event label key");
  h.event_count = r.u16(300, "event count");
  for (int i = 0; i < 18; ++i) {
    h.event_times[i] = r.f32(304 + 4 * i, "event time");
    h.event_display[i] = r.u8(376 + i, "event display flag");
    h.event_labels[i] = rtrim(r.str(396 + 4 * i, 4, "event label"));
  }
}

std::vector<std::string> concat_strings(const C3dFile& f, std::string_view group, std::string_view base) {
  std::vector<std::string> out;
  if (const C3dParameter* p = f.parameter(group, base)) {
    auto v = p->as_strings();
    out.insert(out.end(), v.begin(), v.end());
  }
  for (int i = 2;; ++i) {
    const C3dParameter* p = f.parameter(group, fmt::format("{}{}", base, i));
    if (!p) break;
    auto v = p->as_strings();
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

void fit_labels(std::vector<std::string>& v, int n, bool uname) {
  if (static_cast<int>(v.size()) > n) v.resize(static_cast<std::size_t>(n));
  while (static_cast<int>(v.size()) < n) v.push_back(uname ? fmt::format("uname*{}", v.size() + 1) : std::string());
}

double first_double(const C3dParameter* p, double fallback) {
  if (!p || p->type == -1) return fallback;
  auto v = p->as_doubles();
  return v.empty() ? fallback : v[0];
}

// Frame-number fields (POINT:FRAMES, TRIAL:ACTUAL_*_FIELD) stored as int16
// are unsigned; stored as float they are taken as is.
std::int64_t first_unsigned(const C3dParameter* p, std::int64_t fallback) {
  if (!p || p->type == -1 || p->element_count() == 0) return fallback;
  if (p->type == 4) {
    const double d = p->as_doubles()[0];
    if (!std::isfinite(d) || d < 0 || d > 4.0e9) return fallback;
    return static_cast<std::int64_t>(d);
  }
  return p->as_uints()[0];
}

std::int64_t field_value(const C3dParameter* p) {
  // TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD: two unsigned words, (v[1] << 16) | v[0].
  if (!p || p->type != 2 || p->element_count() < 2) return -1;
  auto v = p->as_uints();
  return (static_cast<std::int64_t>(v[1]) << 16) | v[0];
}

void read_events(Reader& r, C3dFile& f) {
  // Parameter events (EVENT group, or BKIN's EVENTS group) take precedence
  // over the header event block, as in BTK.
  for (const char* gname : {"EVENT", "EVENTS"}) {
    const C3dGroup* g = f.group(gname);
    if (!g) continue;
    const C3dParameter* times = g->find("TIMES");
    if (!times || times->type == -1) continue;
    auto labels = g->find("LABELS") ? g->find("LABELS")->as_strings() : std::vector<std::string>{};
    auto descs = g->find("DESCRIPTIONS") ? g->find("DESCRIPTIONS")->as_strings() : std::vector<std::string>{};
    auto contexts = g->find("CONTEXTS") ? g->find("CONTEXTS")->as_strings() : std::vector<std::string>{};
    auto t = times->as_doubles();
    std::size_t n = t.size() / 2;
    if (const C3dParameter* used = g->find("USED"); used && used->type != -1 && used->element_count() > 0)
      n = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(0, used->as_ints()[0])));
    for (std::size_t i = 0; i < n; ++i) {
      C3dEvent e;
      e.label = i < labels.size() ? labels[i] : std::string();
      e.description = i < descs.size() ? descs[i] : std::string();
      e.context = i < contexts.size() ? contexts[i] : std::string();
      e.time_s = 60.0 * t[2 * i] + t[2 * i + 1];
      f.events.push_back(std::move(e));
    }
    if (!f.events.empty()) return;
  }
  const int n = std::min(f.header.event_count, 18);
  for (int i = 0; i < n; ++i) {
    C3dEvent e;
    e.label = f.header.event_labels[i];
    e.time_s = f.header.event_times[i];
    e.display = f.header.event_display[i] != 0;
    f.events.push_back(std::move(e));
  }
}

}  // namespace

// ---------------------------------------------------------------------------
// C3dParameter / C3dGroup / C3dFile accessors

std::size_t C3dParameter::element_count() const {
  const std::size_t w = static_cast<std::size_t>(std::abs(type));
  return w == 0 ? 0 : raw.size() / w;
}

std::vector<double> C3dParameter::as_doubles() const {
  std::vector<double> v;
  const std::size_t n = element_count();
  v.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    switch (type) {
      case -1:
      case 1:
        v.push_back(static_cast<double>(static_cast<std::int8_t>(raw[i])));
        break;
      case 2:
        v.push_back(static_cast<double>(static_cast<std::int16_t>(raw[2 * i] | (raw[2 * i + 1] << 8))));
        break;
      case 4:
        v.push_back(static_cast<double>(intel_float(&raw[4 * i])));
        break;
      default:
        break;
    }
  }
  return v;
}

std::vector<int> C3dParameter::as_ints() const {
  std::vector<int> v;
  for (double d : as_doubles()) {
    if (!std::isfinite(d)) d = 0;
    d = std::clamp(d, static_cast<double>(std::numeric_limits<int>::min()),
                   static_cast<double>(std::numeric_limits<int>::max()));
    v.push_back(static_cast<int>(d));
  }
  return v;
}

std::vector<unsigned> C3dParameter::as_uints() const {
  std::vector<unsigned> v;
  const std::size_t n = element_count();
  for (std::size_t i = 0; i < n; ++i) {
    if (type == 2)
      v.push_back(static_cast<unsigned>(raw[2 * i] | (raw[2 * i + 1] << 8)));
    else if (type == 1 || type == -1)
      v.push_back(raw[i]);
    else {
      const double d = intel_float(&raw[4 * i]);
      v.push_back(std::isfinite(d) && d > 0 && d < 4.0e9 ? static_cast<unsigned>(d) : 0u);
    }
  }
  return v;
}

std::vector<std::string> C3dParameter::as_strings() const {
  std::vector<std::string> out;
  if (type != -1) {
    for (double d : as_doubles()) out.push_back(fmt::format("{}", d));
    return out;
  }
  const std::string all(raw.begin(), raw.end());
  if (dims.size() <= 1) {
    out.push_back(rtrim(all));
    return out;
  }
  const std::size_t len = static_cast<std::size_t>(dims[0]);
  std::size_t count = 1;
  for (std::size_t i = 1; i < dims.size(); ++i) count *= static_cast<std::size_t>(dims[i]);
  for (std::size_t i = 0; i < count; ++i)
    out.push_back(len == 0 || (i + 1) * len > all.size() ? std::string() : rtrim(all.substr(i * len, len)));
  return out;
}

const C3dParameter* C3dGroup::find(std::string_view n) const {
  for (const auto& p : parameters)
    if (iequals(p.name, n)) return &p;
  return nullptr;
}

const C3dGroup* C3dFile::group(std::string_view n) const {
  for (const auto& g : groups)
    if (iequals(g.name, n)) return &g;
  return nullptr;
}

const C3dParameter* C3dFile::parameter(std::string_view g, std::string_view p) const {
  const C3dGroup* grp = group(g);
  return grp ? grp->find(p) : nullptr;
}

// ---------------------------------------------------------------------------

C3dFile parse_c3d(std::string_view bytes, const std::string& name) {
  Reader r(bytes, name);
  C3dFile f;
  f.name = name;
  if (r.size() < kBlock)
    r.fail(r.size(), fmt::format("file shorter than the 512-byte C3D header ({} bytes)", r.size()));

  // Processor type lives in the parameter section, so it is read first.
  const int first_block = r.u8(0, "first parameter block");
  if (first_block < 2)
    r.fail(0, fmt::format("first parameter block is {} (expected >= 2: the header is block 1)", first_block));
  const std::int64_t pstart = (first_block - 1) * kBlock;
  r.need(pstart, 4, "parameter section header");
  f.parameter_blocks = r.u8(pstart + 2, "parameter block count");
  const int proc = r.u8(pstart + 3, "processor type");
  switch (proc) {
    case 84: r.processor = C3dProcessor::Intel; break;
    case 85: r.processor = C3dProcessor::DEC; break;
    case 86: r.processor = C3dProcessor::MIPS; break;
    default:
      r.fail(pstart + 3, fmt::format("processor type {} (expected 84 Intel, 85 DEC or 86 MIPS)", proc));
  }
  f.processor = r.processor;
  parse_header(r, f);
  parse_parameters(r, f);

  const C3dHeader& h = f.header;
  if (!f.group("POINT")) f.warnings.push_back("no POINT group");

  // --- points: count, scale, rate
  f.point_count = h.point_count;
  if (const C3dParameter* used = f.parameter("POINT", "USED")) {
    const std::int64_t u = first_unsigned(used, h.point_count);
    if (u != h.point_count)
      f.warnings.push_back(fmt::format("POINT:USED is {} but the header says {} points; the header is used", u,
                                       h.point_count));
  }
  f.point_scale = first_double(f.parameter("POINT", "SCALE"), h.scale);
  if (f.point_scale == 0.0 || !std::isfinite(f.point_scale)) f.point_scale = h.scale;
  if (!std::isfinite(f.point_scale)) r.fail(12, "the point scale factor is not a finite number");
  f.float_storage = f.point_scale < 0;
  f.point_rate = first_double(f.parameter("POINT", "RATE"), h.frame_rate);
  if (!std::isfinite(f.point_rate) || f.point_rate <= 0) f.point_rate = h.frame_rate;
  if (!std::isfinite(f.point_rate)) f.point_rate = 0;
  if (const C3dParameter* u = f.parameter("POINT", "UNITS"); u && u->type == -1) {
    auto s = u->as_strings();
    if (!s.empty()) f.point_units = s[0];
  }
  f.point_labels = concat_strings(f, "POINT", "LABELS");
  fit_labels(f.point_labels, f.point_count, true);
  f.point_descriptions = concat_strings(f, "POINT", "DESCRIPTIONS");
  fit_labels(f.point_descriptions, f.point_count, false);

  // --- frames: header words (unsigned), TRIAL:ACTUAL_*_FIELD for long takes,
  // POINT:FRAMES when the header's 16-bit last frame overflowed.
  std::int64_t first = h.first_frame, last = h.last_frame;
  const std::int64_t af = field_value(f.parameter("TRIAL", "ACTUAL_START_FIELD"));
  const std::int64_t al = field_value(f.parameter("TRIAL", "ACTUAL_END_FIELD"));
  if (af >= 0 && al >= af) first = af, last = al;
  std::int64_t claimed = last >= first ? last - first + 1 : 0;
  const std::int64_t pframes = first_unsigned(f.parameter("POINT", "FRAMES"), -1);
  if (pframes > claimed && (claimed == 0 || h.last_frame == 65535)) claimed = pframes;
  f.first_frame = static_cast<int>(std::min<std::int64_t>(first, std::numeric_limits<int>::max()));

  // --- analog layout
  const int A = h.analog_values_per_frame;
  int channels = 0;
  if (const C3dParameter* used = f.parameter("ANALOG", "USED"))
    channels = static_cast<int>(std::min<std::int64_t>(first_unsigned(used, 0), 65535));
  else if (A > 0)
    channels = h.analog_samples_per_frame > 0 && A % h.analog_samples_per_frame == 0 ? A / h.analog_samples_per_frame : A;
  f.analog_samples_per_frame = 1;
  if (A == 0) {
    if (channels > 0) f.warnings.push_back(fmt::format("ANALOG:USED is {} but the header stores no analog values", channels));
    channels = 0;
  } else if (channels > 0 && A % channels == 0) {
    f.analog_samples_per_frame = A / channels;
  } else {
    f.warnings.push_back(fmt::format("{} analog values per frame do not divide into {} channels; analogs skipped", A,
                                     channels));
    channels = 0;
  }
  f.analog_channels = channels;
  f.analog_rate = first_double(f.parameter("ANALOG", "RATE"), 0.0);
  if (!std::isfinite(f.analog_rate) || f.analog_rate <= 0) f.analog_rate = f.point_rate * (channels > 0 ? f.analog_samples_per_frame : 1);
  if (!f.parameter("ANALOG", "RATE")) f.analog_rate = f.point_rate * (channels > 0 ? f.analog_samples_per_frame : 1);

  if (channels > 0) {
    f.analog_labels = concat_strings(f, "ANALOG", "LABELS");
    fit_labels(f.analog_labels, channels, true);
    f.analog_descriptions = concat_strings(f, "ANALOG", "DESCRIPTIONS");
    fit_labels(f.analog_descriptions, channels, false);
    f.analog_units = concat_strings(f, "ANALOG", "UNITS");
    fit_labels(f.analog_units, channels, false);
    f.analog_gen_scale = first_double(f.parameter("ANALOG", "GEN_SCALE"), 1.0);
    bool unsigned_format = false;
    if (const C3dParameter* fm = f.parameter("ANALOG", "FORMAT"); fm && fm->type == -1) {
      auto s = fm->as_strings();
      unsigned_format = !s.empty() && iequals(s[0], "UNSIGNED");
    }
    f.analog_scale.assign(channels, 1.0);
    f.analog_offset.assign(channels, 0.0);
    if (const C3dParameter* sc = f.parameter("ANALOG", "SCALE"); sc && sc->type != -1) {
      auto v = sc->as_doubles();
      for (int c = 0; c < channels && c < static_cast<int>(v.size()); ++c) f.analog_scale[c] = v[c];
    }
    if (const C3dParameter* of = f.parameter("ANALOG", "OFFSET"); of && of->type != -1) {
      if (unsigned_format && of->type == 2) {
        auto v = of->as_uints();
        for (int c = 0; c < channels && c < static_cast<int>(v.size()); ++c) f.analog_offset[c] = v[c];
      } else {
        auto v = of->as_doubles();
        for (int c = 0; c < channels && c < static_cast<int>(v.size()); ++c) f.analog_offset[c] = v[c];
      }
    }
    f.analog_unsigned = unsigned_format;
  }

  // --- data section
  std::int64_t data_block = first_unsigned(f.parameter("POINT", "DATA_START"), 0);
  if (data_block <= 0) data_block = h.data_start_block;
  if (data_block <= 0)
    r.fail(16, "data start block is 0 in the header and POINT:DATA_START (expected a 1-based block number)");
  f.data_offset = (data_block - 1) * kBlock;
  if (f.data_offset <= pstart)
    f.warnings.push_back(fmt::format("data block {} does not follow the parameter section (block {})", data_block,
                                     first_block));
  const std::int64_t W = f.float_storage ? 4 : 2;
  const std::int64_t frame_bytes = static_cast<std::int64_t>(f.point_count) * 4 * W + static_cast<std::int64_t>(A) * W;
  std::int64_t frames = claimed;
  if (frame_bytes > 0) {
    const std::int64_t avail = f.data_offset >= r.size() ? 0 : (r.size() - f.data_offset) / frame_bytes;
    if (avail < claimed) {
      f.warnings.push_back(fmt::format("data section truncated: {} frames claimed but only {} complete frames in "
                                       "the file (from byte {})",
                                       claimed, avail, f.data_offset));
      frames = avail;
    }
  } else if (claimed > 1000000000) {
    frames = 0;
  }
  f.frames_claimed = static_cast<int>(std::min<std::int64_t>(claimed, std::numeric_limits<int>::max()));
  f.frames = static_cast<int>(std::min<std::int64_t>(frames, std::numeric_limits<int>::max()));
  f.last_frame = static_cast<int>(std::min<std::int64_t>(first + claimed - 1, std::numeric_limits<int>::max()));

  const std::size_t P = static_cast<std::size_t>(f.point_count);
  const std::size_t F = static_cast<std::size_t>(f.frames);
  f.points.assign(F * P, Eigen::Vector3f::Zero());
  f.residuals.assign(F * P, -1.0f);
  f.camera_masks.assign(F * P, 0);
  const std::size_t S = static_cast<std::size_t>(f.analog_samples_per_frame);
  const std::size_t C = static_cast<std::size_t>(f.analog_channels);
  f.analogs.assign(F * S * C, 0.0f);
  const float scale = static_cast<float>(f.point_scale);
  const float abs_scale = std::fabs(scale);
  for (std::size_t fr = 0; fr < F; ++fr) {
    std::int64_t off = f.data_offset + static_cast<std::int64_t>(fr) * frame_bytes;
    for (std::size_t p = 0; p < P; ++p, off += 4 * W) {
      float x, y, z;
      std::int16_t w4;
      if (f.float_storage) {
        x = r.f32_unchecked(off), y = r.f32_unchecked(off + 4), z = r.f32_unchecked(off + 8);
        const float fw = r.f32_unchecked(off + 12);
        // The 4th word of a float file holds the integer value of the int16
        // word as a float (Qualisys writes 65535.0 for -1).
        if (!std::isfinite(fw))
          w4 = -1;
        else {
          const double c = std::clamp(static_cast<double>(fw), -2147483648.0, 2147483647.0);
          const auto i = static_cast<std::int64_t>(c);
          w4 = static_cast<std::int16_t>(static_cast<std::uint16_t>(static_cast<std::uint64_t>(i) & 0xFFFF));
        }
      } else {
        x = static_cast<float>(static_cast<std::int16_t>(r.u16_unchecked(off))) * scale;
        y = static_cast<float>(static_cast<std::int16_t>(r.u16_unchecked(off + 2))) * scale;
        z = static_cast<float>(static_cast<std::int16_t>(r.u16_unchecked(off + 4))) * scale;
        w4 = static_cast<std::int16_t>(r.u16_unchecked(off + 6));
      }
      const std::size_t k = fr * P + p;
      if (w4 < 0) continue;  // invalid: zero xyz, residual -1
      f.points[k] = Eigen::Vector3f(x, y, z);
      f.residuals[k] = static_cast<float>(w4 & 0xFF) * abs_scale;
      f.camera_masks[k] = static_cast<std::uint8_t>((w4 >> 8) & 0x7F);
    }
    if (C == 0) continue;
    for (std::size_t s = 0; s < S; ++s) {
      for (std::size_t c = 0; c < C; ++c, off += W) {
        double raw;
        if (f.float_storage)
          raw = r.f32_unchecked(off);
        else if (f.analog_unsigned)
          raw = r.u16_unchecked(off);
        else
          raw = static_cast<std::int16_t>(r.u16_unchecked(off));
        f.analogs[(fr * S + s) * C + c] =
            static_cast<float>((raw - f.analog_offset[c]) * f.analog_gen_scale * f.analog_scale[c]);
      }
    }
  }

  // --- point types (BTK): labels listed in POINT:ANGLES, FORCES, ... .
  f.point_types.assign(P, C3dPointType::Marker);
  const std::pair<const char*, C3dPointType> kinds[] = {{"ANGLES", C3dPointType::Angle},
                                                       {"FORCES", C3dPointType::Force},
                                                       {"MOMENTS", C3dPointType::Moment},
                                                       {"POWERS", C3dPointType::Power},
                                                       {"SCALARS", C3dPointType::Scalar},
                                                       {"REACTIONS", C3dPointType::Reaction}};
  for (const auto& [pname, kind] : kinds) {
    const C3dParameter* lp = f.parameter("POINT", pname);
    if (!lp || lp->type != -1) continue;
    for (const auto& lab : lp->as_strings()) {
      if (lab.empty()) continue;
      for (std::size_t p = 0; p < P; ++p)
        if (f.point_labels[p] == lab) f.point_types[p] = kind;
    }
  }
  if (const C3dParameter* g = f.parameter("ANALOG", "GAIN"); g && g->type != -1) {
    auto v = g->as_ints();
    f.analog_gains.assign(C, 0);
    for (std::size_t c = 0; c < C && c < v.size(); ++c) f.analog_gains[c] = v[c];
  }
  read_events(r, f);
  return f;
}

C3dFile read_c3d(const std::filesystem::path& path) {
  const std::string bytes = read_file(path);
  return parse_c3d(bytes, path.string());
}

double c3d_metres_per_unit(const C3dFile& f) {
  const std::string u = rtrim(f.point_units);
  if (u.empty()) return 0.001;  // the specification's default
  if (const auto unit = parse_length_unit(u)) return *unit;
  throw Error::in_file(f.name, fmt::format("POINT:UNITS is '{}' (expected mm, cm, dm, m or in)", f.point_units));
}

MarkerSequence to_marker_sequence(const C3dFile& f) {
  const double unit = c3d_metres_per_unit(f);
  MarkerSequence m;
  m.source_format = "c3d";
  m.fps = f.point_rate;
  m.frames = f.frames;
  std::vector<int> keep;
  for (int p = 0; p < f.point_count; ++p)
    if (f.point_types.empty() || f.point_types[p] == C3dPointType::Marker) {
      keep.push_back(p);
      m.labels.push_back(f.point_labels[p]);
    }
  const std::size_t K = keep.size();
  m.positions.assign(static_cast<std::size_t>(f.frames) * K, Eigen::Vector3f::Zero());
  m.visible.assign(static_cast<std::size_t>(f.frames) * K, 0);
  m.residual.assign(static_cast<std::size_t>(f.frames) * K, -1.0f);
  for (int fr = 0; fr < f.frames; ++fr) {
    for (std::size_t k = 0; k < K; ++k) {
      const std::size_t src = static_cast<std::size_t>(fr) * f.point_count + keep[k];
      const std::size_t dst = static_cast<std::size_t>(fr) * K + k;
      // Missing: an invalid 4th word, or x = y = z = 0 exactly (writers that
      // zero the coordinates of lost markers without flagging them).
      if (f.residuals[src] < 0 || (f.points[src].array() == 0.0f).all()) continue;
      m.visible[dst] = 1;
      m.positions[dst] = (f.points[src].cast<double>() * unit).cast<float>();
      m.residual[dst] = static_cast<float>(f.residuals[src] * unit);
    }
  }
  return m;
}

MarkerSequence read_c3d_markers(const std::filesystem::path& path) { return to_marker_sequence(read_c3d(path)); }

}  // namespace omc
