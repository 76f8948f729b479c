#include "openmocap/core/npz.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <cstring>

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"

namespace omc {
namespace {

template <class T>
T load_le(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;  // this code base targets little-endian hosts (x86_64, aarch64)
}
template <class T>
void store_le(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

struct DtypeInfo {
  char kind;     // f, i, u, b, U, S
  size_t size;   // bytes per element
};

DtypeInfo parse_dtype(const std::string& d, const std::string& name) {
  if (d.size() < 3) throw Error::in_file(name, fmt::format("unsupported dtype '{}'", d));
  char order = d[0], kind = d[1];
  if (order == '>' && d.substr(1) != "u1" && d.substr(1) != "i1" && d.substr(1) != "b1")
    throw Error::in_file(name, fmt::format("big-endian dtype '{}' is not supported", d));
  size_t n = 0;
  for (size_t i = 2; i < d.size(); ++i) {
    if (d[i] < '0' || d[i] > '9') throw Error::in_file(name, fmt::format("unsupported dtype '{}'", d));
    n = n * 10 + (d[i] - '0');
    if (n > (1u << 20)) throw Error::in_file(name, fmt::format("dtype '{}' is too wide", d));
  }
  if (kind == 'U') return {kind, n * 4};
  if (kind == 'S') return {kind, n};
  if ((kind == 'f' && (n == 4 || n == 8)) || ((kind == 'i' || kind == 'u') && (n == 1 || n == 2 || n == 4 || n == 8)) ||
      (kind == 'b' && n == 1))
    return {kind, n};
  throw Error::in_file(name, fmt::format("unsupported dtype '{}'", d));
}

std::string shape_str(const std::vector<size_t>& shape) {
  if (shape.empty()) return "()";
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += fmt::format("{}{}", shape[i], shape.size() == 1 ? "," : (i + 1 < shape.size() ? ", " : ""));
  return s + ")";
}

// Raw deflate (zip method 8) in and out.
std::string inflate_raw(std::string_view in, size_t expected, const std::string& name) {
  std::string out(expected, '\0');
  z_stream zs{};
  if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) throw Error::in_file(name, "zlib init failed");
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  int ret = inflate(&zs, Z_FINISH);
  size_t produced = zs.total_out;
  inflateEnd(&zs);
  if (ret != Z_STREAM_END || produced != expected)
    throw Error::in_file(name, fmt::format("corrupt deflate data (got {} of {} bytes)", produced, expected));
  return out;
}

std::string deflate_raw(std::string_view in) {
  z_stream zs{};
  deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY);
  std::string out(deflateBound(&zs, in.size()), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = static_cast<uInt>(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

}  // namespace

size_t NpyArray::size() const {
  size_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

size_t NpyArray::item_size() const { return parse_dtype(dtype, "npy").size; }

std::vector<double> NpyArray::to_doubles() const {
  auto info = parse_dtype(dtype, "npy");
  const size_t n = size();
  std::vector<double> out(n);
  const char* p = data.data();
  for (size_t i = 0; i < n; ++i, p += info.size) {
    switch (info.kind) {
      case 'f': out[i] = info.size == 4 ? load_le<float>(p) : load_le<double>(p); break;
      case 'i':
        out[i] = info.size == 1 ? load_le<int8_t>(p) : info.size == 2 ? load_le<int16_t>(p)
                 : info.size == 4 ? load_le<int32_t>(p) : static_cast<double>(load_le<int64_t>(p));
        break;
      case 'u': case 'b':
        out[i] = info.size == 1 ? load_le<uint8_t>(p) : info.size == 2 ? load_le<uint16_t>(p)
                 : info.size == 4 ? load_le<uint32_t>(p) : static_cast<double>(load_le<uint64_t>(p));
        break;
      default: throw Error(fmt::format("npy: dtype '{}' is not numeric", dtype));
    }
  }
  return out;
}

std::vector<float> NpyArray::to_floats() const {
  auto d = to_doubles();
  return {d.begin(), d.end()};
}

std::vector<int64_t> NpyArray::to_ints() const {
  auto info = parse_dtype(dtype, "npy");
  if (info.kind == 'i' && info.size == 8) {
    std::vector<int64_t> out(size());
    for (size_t i = 0; i < out.size(); ++i) out[i] = load_le<int64_t>(data.data() + 8 * i);
    return out;
  }
  auto d = to_doubles();
  std::vector<int64_t> out(d.size());
  for (size_t i = 0; i < d.size(); ++i) out[i] = static_cast<int64_t>(d[i]);
  return out;
}

std::vector<std::string> NpyArray::to_strings() const {
  auto info = parse_dtype(dtype, "npy");
  if (info.kind != 'U' && info.kind != 'S') throw Error(fmt::format("npy: dtype '{}' is not a string type", dtype));
  std::vector<std::string> out(size());
  for (size_t i = 0; i < out.size(); ++i) {
    const char* p = data.data() + i * info.size;
    std::string s;
    if (info.kind == 'S') {
      s.assign(p, strnlen(p, info.size));
    } else {
      for (size_t c = 0; c < info.size / 4; ++c) {
        uint32_t cp = load_le<uint32_t>(p + 4 * c);
        if (cp == 0) break;
        // UTF-8 encode.
        if (cp < 0x80) s.push_back(static_cast<char>(cp));
        else if (cp < 0x800) { s.push_back(static_cast<char>(0xC0 | (cp >> 6))); s.push_back(static_cast<char>(0x80 | (cp & 0x3F))); }
        else if (cp < 0x10000) { s.push_back(static_cast<char>(0xE0 | (cp >> 12))); s.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F))); s.push_back(static_cast<char>(0x80 | (cp & 0x3F))); }
        else { s.push_back(static_cast<char>(0xF0 | (cp >> 18))); s.push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F))); s.push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F))); s.push_back(static_cast<char>(0x80 | (cp & 0x3F))); }
      }
    }
    out[i] = std::move(s);
  }
  return out;
}

namespace {
template <class T>
NpyArray make_array(const char* dtype, std::vector<size_t> shape, const T* values) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  a.data.assign(reinterpret_cast<const char*>(values), a.size() * sizeof(T));
  return a;
}
}  // namespace

NpyArray NpyArray::from_floats(std::vector<size_t> shape, const float* v) { return make_array("<f4", std::move(shape), v); }
NpyArray NpyArray::from_doubles(std::vector<size_t> shape, const double* v) { return make_array("<f8", std::move(shape), v); }
NpyArray NpyArray::from_int32(std::vector<size_t> shape, const int32_t* v) { return make_array("<i4", std::move(shape), v); }
NpyArray NpyArray::from_uint8(std::vector<size_t> shape, const uint8_t* v) { return make_array("|u1", std::move(shape), v); }
NpyArray NpyArray::scalar(float value) { return make_array("<f4", {}, &value); }

NpyArray NpyArray::from_strings(std::vector<size_t> shape, const std::vector<std::string>& values, size_t width) {
  NpyArray a;
  a.shape = std::move(shape);
  if (a.size() != values.size()) throw Error("npy: string count differs from the shape");
  // Decode UTF-8 to code points first so that the width counts characters.
  std::vector<std::u32string> cps;
  for (const auto& s : values) {
    std::u32string u;
    for (size_t i = 0; i < s.size();) {
      unsigned char c = s[i];
      uint32_t cp;
      int extra = c < 0x80 ? 0 : c < 0xE0 ? 1 : c < 0xF0 ? 2 : 3;
      cp = extra == 0 ? c : c & (0x3F >> extra);
      for (int k = 1; k <= extra && i + k < s.size(); ++k) cp = (cp << 6) | (s[i + k] & 0x3F);
      i += extra + 1;
      u.push_back(cp);
    }
    width = std::max(width, u.size());
    cps.push_back(std::move(u));
  }
  if (width == 0) width = 1;
  a.dtype = fmt::format("<U{}", width);
  a.data.assign(a.size() * width * 4, '\0');
  for (size_t i = 0; i < cps.size(); ++i) {
    if (cps[i].size() > width) throw Error(fmt::format("npy: string '{}' is longer than {} characters", values[i], width));
    std::memcpy(a.data.data() + i * width * 4, cps[i].data(), cps[i].size() * 4);
  }
  return a;
}

std::string encode_npy(const NpyArray& a) {
  std::string header = fmt::format("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", a.dtype, shape_str(a.shape));
  // Pad with spaces so that magic + len + header + '\n' is a multiple of 64.
  size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  store_le<uint16_t>(out, static_cast<uint16_t>(header.size()));
  out += header;
  out += a.data;
  return out;
}

NpyArray decode_npy(std::string_view b, const std::string& name) {
  if (b.size() < 10 || b.substr(0, 6) != std::string_view("\x93NUMPY", 6))
    throw Error::at_offset(name, 0, "not an .npy array (magic \\x93NUMPY missing)");
  const int major = static_cast<unsigned char>(b[6]);
  size_t header_len, start;
  if (major == 1) {
    header_len = load_le<uint16_t>(b.data() + 8);
    start = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) throw Error::at_offset(name, 8, "truncated .npy header");
    header_len = load_le<uint32_t>(b.data() + 8);
    start = 12;
  } else {
    throw Error::at_offset(name, 6, fmt::format("unsupported .npy format version {}", major));
  }
  if (start + header_len > b.size()) throw Error::at_offset(name, static_cast<int64_t>(start), "truncated .npy header");
  std::string_view h = b.substr(start, header_len);
  auto field = [&](std::string_view key) -> std::string_view {
    auto k = h.find(key);
    if (k == std::string_view::npos)
      throw Error::at_offset(name, static_cast<int64_t>(start), fmt::format(".npy header lacks {}", key));
    auto colon = h.find(':', k);
    if (colon == std::string_view::npos) throw Error::at_offset(name, static_cast<int64_t>(start), "malformed .npy header");
    return h.substr(colon + 1);
  };
  NpyArray a;
  {
    auto v = field("'descr'");
    auto q1 = v.find('\''), q2 = v.find('\'', q1 + 1);
    if (q1 == std::string_view::npos || q2 == std::string_view::npos)
      throw Error::at_offset(name, static_cast<int64_t>(start), "malformed 'descr' in .npy header");
    a.dtype = std::string(v.substr(q1 + 1, q2 - q1 - 1));
  }
  {
    auto v = field("'fortran_order'");
    while (!v.empty() && v.front() == ' ') v.remove_prefix(1);
    if (v.rfind("True", 0) == 0) throw Error::in_file(name, "Fortran-ordered arrays are not supported");
  }
  {
    auto v = field("'shape'");
    auto p1 = v.find('('), p2 = v.find(')');
    if (p1 == std::string_view::npos || p2 == std::string_view::npos || p2 < p1)
      throw Error::at_offset(name, static_cast<int64_t>(start), "malformed 'shape' in .npy header");
    std::string_view dims = v.substr(p1 + 1, p2 - p1 - 1);
    size_t i = 0;
    while (i < dims.size()) {
      while (i < dims.size() && (dims[i] == ' ' || dims[i] == ',')) ++i;
      if (i >= dims.size()) break;
      size_t n = 0;
      bool any = false;
      while (i < dims.size() && dims[i] >= '0' && dims[i] <= '9') {
        n = n * 10 + (dims[i++] - '0');
        any = true;
        if (n > (size_t(1) << 40)) throw Error::in_file(name, "implausible .npy dimension");
      }
      if (!any) throw Error::at_offset(name, static_cast<int64_t>(start), "malformed 'shape' in .npy header");
      a.shape.push_back(n);
    }
  }
  auto info = parse_dtype(a.dtype, name);
  const size_t bytes = a.size() * info.size;
  const size_t data_start = start + header_len;
  if (b.size() - data_start < bytes)
    throw Error::at_offset(name, static_cast<int64_t>(b.size()),
                           fmt::format("truncated .npy data: shape {} of {} needs {} bytes, {} present",
                                       shape_str(a.shape), a.dtype, bytes, b.size() - data_start));
  a.data.assign(b.data() + data_start, bytes);
  return a;
}

NpzArchive parse_npz(std::string_view b, const std::string& name) {
  // End of central directory: the last 0x06054b50 signature.
  if (b.size() < 22) throw Error::at_offset(name, 0, "not an .npz (zip) file: too short");
  size_t eocd = std::string_view::npos;
  for (size_t i = b.size() - 22 + 1; i-- > 0 && b.size() - i < 22 + 65536;) {
    if (load_le<uint32_t>(b.data() + i) == 0x06054b50) { eocd = i; break; }
  }
  if (eocd == std::string_view::npos) throw Error::at_offset(name, 0, "not an .npz (zip) file: no end of central directory");
  uint64_t entries = load_le<uint16_t>(b.data() + eocd + 10);
  uint64_t cd_offset = load_le<uint32_t>(b.data() + eocd + 16);
  // Zip64 end of central directory locator, just before the EOCD.
  if ((cd_offset == 0xFFFFFFFFu || entries == 0xFFFF) && eocd >= 20 &&
      load_le<uint32_t>(b.data() + eocd - 20) == 0x07064b50) {
    uint64_t z64 = load_le<uint64_t>(b.data() + eocd - 20 + 8);
    if (z64 + 56 > b.size() || load_le<uint32_t>(b.data() + z64) != 0x06064b50)
      throw Error::at_offset(name, static_cast<int64_t>(z64), "bad zip64 end of central directory");
    entries = load_le<uint64_t>(b.data() + z64 + 32);
    cd_offset = load_le<uint64_t>(b.data() + z64 + 48);
  }
  NpzArchive out;
  size_t p = cd_offset;
  for (uint64_t e = 0; e < entries; ++e) {
    if (p + 46 > b.size() || load_le<uint32_t>(b.data() + p) != 0x02014b50)
      throw Error::at_offset(name, static_cast<int64_t>(p), "bad zip central directory entry");
    const uint16_t method = load_le<uint16_t>(b.data() + p + 10);
    uint64_t csize = load_le<uint32_t>(b.data() + p + 20);
    uint64_t usize = load_le<uint32_t>(b.data() + p + 24);
    const uint16_t nlen = load_le<uint16_t>(b.data() + p + 28);
    const uint16_t xlen = load_le<uint16_t>(b.data() + p + 30);
    const uint16_t clen = load_le<uint16_t>(b.data() + p + 32);
    uint64_t local = load_le<uint32_t>(b.data() + p + 42);
    if (p + 46 + nlen + xlen > b.size()) throw Error::at_offset(name, static_cast<int64_t>(p), "truncated zip entry");
    std::string entry(b.substr(p + 46, nlen));
    // Zip64 extra field (id 1): sizes and offset that overflow 32 bits.
    for (size_t x = p + 46 + nlen; x + 4 <= p + 46 + nlen + xlen;) {
      uint16_t id = load_le<uint16_t>(b.data() + x), len = load_le<uint16_t>(b.data() + x + 2);
      if (id == 1) {
        size_t q = x + 4;
        if (usize == 0xFFFFFFFFu && q + 8 <= x + 4 + len) { usize = load_le<uint64_t>(b.data() + q); q += 8; }
        if (csize == 0xFFFFFFFFu && q + 8 <= x + 4 + len) { csize = load_le<uint64_t>(b.data() + q); q += 8; }
        if (local == 0xFFFFFFFFu && q + 8 <= x + 4 + len) { local = load_le<uint64_t>(b.data() + q); }
      }
      x += 4 + len;
    }
    p += 46 + nlen + xlen + clen;
    const std::string where = name + "[" + entry + "]";
    if (local + 30 > b.size() || load_le<uint32_t>(b.data() + local) != 0x04034b50)
      throw Error::at_offset(name, static_cast<int64_t>(local), fmt::format("bad local header of entry '{}'", entry));
    const size_t data = local + 30 + load_le<uint16_t>(b.data() + local + 26) + load_le<uint16_t>(b.data() + local + 28);
    if (data > b.size() || b.size() - data < csize)
      throw Error::at_offset(name, static_cast<int64_t>(data), fmt::format("entry '{}' is truncated", entry));
    std::string_view raw = b.substr(data, csize);
    std::string bytes;
    if (method == 0) bytes.assign(raw);
    else if (method == 8) bytes = inflate_raw(raw, usize, where);
    else throw Error::in_file(where, fmt::format("unsupported zip compression method {}", method));
    std::string key = entry;
    if (key.size() > 4 && key.compare(key.size() - 4, 4, ".npy") == 0) key.resize(key.size() - 4);
    out[key] = decode_npy(bytes, where);
  }
  return out;
}

NpzArchive read_npz(const std::filesystem::path& path) { return parse_npz(read_file(path), path.string()); }

std::string encode_npz(const NpzArchive& arrays, bool compress) {
  std::string out, central;
  uint16_t count = 0;
  for (const auto& [key, array] : arrays) {
    const std::string entry = key + ".npy";
    const std::string npy = encode_npy(array);
    const std::string body = compress ? deflate_raw(npy) : npy;
    const uint32_t crc = static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(npy.data()), static_cast<uInt>(npy.size())));
    const uint16_t method = compress ? 8 : 0;
    if (npy.size() >= 0xFFFFFFFFu || out.size() >= 0xFFFFFFFFu) throw Error("npz: archives over 4 GiB are not supported");
    const uint32_t offset = static_cast<uint32_t>(out.size());
    store_le<uint32_t>(out, 0x04034b50);
    store_le<uint16_t>(out, 20);
    store_le<uint16_t>(out, 0);
    store_le<uint16_t>(out, method);
    store_le<uint16_t>(out, 0);
    store_le<uint16_t>(out, 0x21);
    store_le<uint32_t>(out, crc);
    store_le<uint32_t>(out, static_cast<uint32_t>(body.size()));
    store_le<uint32_t>(out, static_cast<uint32_t>(npy.size()));
    store_le<uint16_t>(out, static_cast<uint16_t>(entry.size()));
    store_le<uint16_t>(out, 0);
    out += entry;
    out += body;
    store_le<uint32_t>(central, 0x02014b50);
    store_le<uint16_t>(central, 20);
    store_le<uint16_t>(central, 20);
    store_le<uint16_t>(central, 0);
    store_le<uint16_t>(central, method);
    store_le<uint16_t>(central, 0);
    store_le<uint16_t>(central, 0x21);
    store_le<uint32_t>(central, crc);
    store_le<uint32_t>(central, static_cast<uint32_t>(body.size()));
    store_le<uint32_t>(central, static_cast<uint32_t>(npy.size()));
    store_le<uint16_t>(central, static_cast<uint16_t>(entry.size()));
    store_le<uint16_t>(central, 0);
    store_le<uint16_t>(central, 0);
    store_le<uint16_t>(central, 0);
    store_le<uint16_t>(central, 0);
    store_le<uint32_t>(central, 0);
    store_le<uint32_t>(central, offset);
    central += entry;
    ++count;
  }
  const uint32_t cd_offset = static_cast<uint32_t>(out.size());
  out += central;
  store_le<uint32_t>(out, 0x06054b50);
  store_le<uint16_t>(out, 0);
  store_le<uint16_t>(out, 0);
  store_le<uint16_t>(out, count);
  store_le<uint16_t>(out, count);
  store_le<uint32_t>(out, static_cast<uint32_t>(central.size()));
  store_le<uint32_t>(out, cd_offset);
  store_le<uint16_t>(out, 0);
  return out;
}

void write_npz(const std::filesystem::path& path, const NpzArchive& arrays, bool compress) {
  write_file_atomic(path, encode_npz(arrays, compress));
}

}  // namespace omc
