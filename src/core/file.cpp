#include "openmocap/core/file.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "openmocap/core/error.hpp"

namespace omc {
namespace fs = std::filesystem;

namespace {
std::string inflate_gzip(const std::string& compressed, const std::string& name) {
  z_stream zs{};
  // 16 + MAX_WBITS: expect a gzip header.
  if (inflateInit2(&zs, 16 + MAX_WBITS) != Z_OK) throw Error::in_file(name, "zlib init failed");
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
  zs.avail_in = static_cast<uInt>(compressed.size());
  std::string out;
  char buf[1 << 16];
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof(buf);
    ret = inflate(&zs, Z_NO_FLUSH);
    if (ret != Z_OK && ret != Z_STREAM_END) {
      auto at = static_cast<std::int64_t>(zs.total_in);
      inflateEnd(&zs);
      throw Error::at_offset(name, at,
                             fmt::format("corrupt or truncated gzip stream ({})",
                                         ret == Z_BUF_ERROR ? "unexpected end" : "bad data"));
    }
    out.append(buf, sizeof(buf) - zs.avail_out);
    if (ret != Z_STREAM_END && zs.avail_in == 0 && zs.avail_out != 0) {
      inflateEnd(&zs);
      throw Error::at_offset(name, static_cast<std::int64_t>(compressed.size()),
                             "truncated gzip stream");
    }
  }
  inflateEnd(&zs);
  return out;
}
}  // namespace

std::string read_file(const fs::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error::in_file(name, "file not found");
  if (fs::is_directory(path, ec)) throw Error::in_file(name, "is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error::in_file(name, "cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string bytes = std::move(ss).str();
  if (path.extension() == ".gz") return inflate_gzip(bytes, name);
  return bytes;
}

void write_file_atomic(const fs::path& path, std::string_view bytes) {
  const std::string name = path.string();
  if (path.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
  }
  fs::path tmp = path;
  tmp += fmt::format(".tmp{}", ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error::in_file(name, "cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error::in_file(name, "write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error::in_file(name, "cannot rename temporary file into place");
  }
}

std::vector<std::string_view> split_lines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) {
      if (start < text.size()) lines.push_back(text.substr(start));
      break;
    }
    size_t len = end - start;
    if (len > 0 && text[start + len - 1] == '\r') --len;
    lines.push_back(text.substr(start, len));
    start = end + 1;
  }
  return lines;
}

}  // namespace omc
