#include "openmocap/stream/websocket.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netinet/tcp.h>
#include <openssl/evp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>

#include "openmocap/core/error.hpp"

namespace omc::stream {

namespace {

constexpr std::string_view kGuid = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";

std::string base64(const unsigned char* data, std::size_t n) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < n; i += 3) {
    const std::uint32_t v = (std::uint32_t{data[i]} << 16) | (i + 1 < n ? std::uint32_t{data[i + 1]} << 8 : 0u) |
                            (i + 2 < n ? std::uint32_t{data[i + 2]} : 0u);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < n ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < n ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// True when the comma-separated header value lists `token` (case-insensitive):
// browsers send "Connection: keep-alive, Upgrade".
bool has_token(std::string_view value, std::string_view token) {
  const std::string v = lower(value), t = lower(token);
  std::size_t start = 0;
  while (start <= v.size()) {
    const std::size_t comma = std::min(v.find(',', start), v.size());
    if (trim(std::string_view(v).substr(start, comma - start)) == t) return true;
    start = comma + 1;
  }
  return false;
}

void set_nonblocking(int fd) {
  const int flags = fcntl(fd, F_GETFL, 0);
  fcntl(fd, F_SETFL, flags | O_NONBLOCK);
}

const std::vector<std::uint8_t>& http_error(int code) {
  static const auto make = [](std::string_view status) {
    const std::string s = fmt::format(
        "HTTP/1.1 {}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{}\n", status,
        status.size() + 1, status);
    return std::vector<std::uint8_t>(s.begin(), s.end());
  };
  static const auto bad = make("400 Bad Request"), busy = make("503 Service Unavailable");
  return code == 503 ? busy : bad;
}

}  // namespace

std::string websocket_accept(std::string_view key) {
  const std::string in = std::string(key) + std::string(kGuid);
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_Digest(in.data(), in.size(), digest, &len, EVP_sha1(), nullptr) != 1 || len != 20)
    throw Error("websocket: SHA-1 failed (OpenSSL)");
  return base64(digest, len);
}

std::vector<std::uint8_t> websocket_frame(std::string_view payload, std::uint8_t opcode) {
  std::vector<std::uint8_t> f;
  f.reserve(payload.size() + 10);
  f.push_back(static_cast<std::uint8_t>(0x80 | (opcode & 0x0F)));  // FIN
  const std::uint64_t n = payload.size();
  if (n < 126) {
    f.push_back(static_cast<std::uint8_t>(n));
  } else if (n <= 0xFFFF) {
    f.push_back(126);
    f.push_back(static_cast<std::uint8_t>(n >> 8));
    f.push_back(static_cast<std::uint8_t>(n));
  } else {
    f.push_back(127);
    for (int s = 56; s >= 0; s -= 8) f.push_back(static_cast<std::uint8_t>(n >> s));
  }
  f.insert(f.end(), payload.begin(), payload.end());
  return f;
}

WebSocketServer::WebSocketServer(const Endpoint& local, WsOptions options) : options_(options) {
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw Error(fmt::format("websocket: socket(): {}", std::strerror(errno)));
  // Lets a restarted server rebind while old connections sit in TIME_WAIT.
  const int one = 1;
  setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local.addr), sizeof local.addr) != 0 ||
      ::listen(fd_, 16) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    throw Error(fmt::format("websocket: cannot listen on {}: {}", local.to_string(), why));
  }
  set_nonblocking(fd_);
}

WebSocketServer::~WebSocketServer() {
  for (Client& c : clients_)
    if (c.fd >= 0) ::close(c.fd);
  if (fd_ >= 0) ::close(fd_);
}

Endpoint WebSocketServer::local() const {
  Endpoint e;
  socklen_t len = sizeof e.addr;
  getsockname(fd_, reinterpret_cast<sockaddr*>(&e.addr), &len);
  return e;
}

int WebSocketServer::clients() const {
  return static_cast<int>(std::count_if(clients_.begin(), clients_.end(), [](const Client& c) {
    return c.fd >= 0 && c.upgraded && !c.closing;
  }));
}

void WebSocketServer::set_hello(std::string text) {
  if (text == hello_) return;
  hello_ = std::move(text);
  const auto frame = websocket_frame(hello_);
  for (Client& c : clients_)
    if (c.fd >= 0 && c.upgraded && !c.closing) {
      queue(c, frame);
      if (!flush(c)) close_client(c);
    }
  std::erase_if(clients_, [](const Client& c) { return c.fd < 0; });
}

void WebSocketServer::queue(Client& c, const std::vector<std::uint8_t>& bytes) {
  c.out.insert(c.out.end(), bytes.begin(), bytes.end());
}

bool WebSocketServer::flush(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK;
    }
    c.out.erase(c.out.begin(), c.out.begin() + n);
  }
  return true;
}

void WebSocketServer::close_client(Client& c) {
  if (c.fd < 0) return;
  ::close(c.fd);
  c.fd = -1;
  if (c.upgraded) ++stats_.closed;
}

void WebSocketServer::accept_all() {
  for (;;) {
    const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: none waiting (errors: try again next poll)
    ++stats_.accepted;
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (static_cast<int>(clients_.size()) >= options_.max_clients) {
      ++stats_.rejected;
      const auto& r = http_error(503);
      (void)::send(fd, r.data(), r.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      continue;
    }
    Client c;
    c.fd = fd;
    c.accepted = std::chrono::steady_clock::now();
    clients_.push_back(std::move(c));
  }
}

bool WebSocketServer::read_client(Client& c) {
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0) return false;  // peer closed
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK;
    }
    c.in.append(buf, static_cast<std::size_t>(n));
    if (c.in.size() > options_.max_request_bytes + options_.max_client_frame + 16) break;
  }
  return true;
}

bool WebSocketServer::handshake(Client& c) {
  const std::size_t end = c.in.find("\r\n\r\n");
  const bool not_get = c.in.size() >= 4 && c.in.compare(0, 4, "GET ") != 0;
  if (end == std::string::npos || not_get) {
    if (c.in.size() <= options_.max_request_bytes && !not_get) return true;  // wait for more
    ++stats_.rejected;
    queue(c, http_error(400));
    c.closing = true;
    return true;
  }
  const std::string_view req(c.in.data(), end);
  bool ok = req.substr(0, 4) == "GET ";
  std::string key, upgrade, connection, version;
  std::size_t pos = req.find("\r\n");
  while (ok && pos != std::string_view::npos && pos < req.size()) {
    const std::size_t next = std::min(req.find("\r\n", pos + 2), req.size());
    const std::string_view line = req.substr(pos + 2, next - pos - 2);
    const std::size_t colon = line.find(':');
    if (colon != std::string_view::npos) {
      const std::string name = lower(trim(line.substr(0, colon)));
      const std::string value(trim(line.substr(colon + 1)));
      if (name == "sec-websocket-key") key = value;
      else if (name == "upgrade") upgrade = value;
      else if (name == "connection") connection = value;
      else if (name == "sec-websocket-version") version = value;
    }
    pos = next == req.size() ? std::string_view::npos : next;
  }
  // The key is base64 of 16 bytes: 24 characters ending in "==".
  ok = ok && key.size() == 24 && key.substr(22) == "==" && has_token(upgrade, "websocket") &&
       has_token(connection, "upgrade") && version == "13";
  if (!ok) {
    ++stats_.rejected;
    queue(c, http_error(400));
    c.closing = true;
    return true;
  }
  const std::string resp = fmt::format(
      "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
      "Sec-WebSocket-Accept: {}\r\n\r\n",
      websocket_accept(key));
  queue(c, std::vector<std::uint8_t>(resp.begin(), resp.end()));
  c.upgraded = true;
  ++stats_.handshakes;
  c.in.erase(0, end + 4);
  if (!hello_.empty()) queue(c, websocket_frame(hello_));
  return true;
}

bool WebSocketServer::client_frames(Client& c) {
  for (;;) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(c.in.data());
    const std::size_t have = c.in.size();
    if (have < 2) return true;
    const std::uint8_t opcode = p[0] & 0x0F;
    const bool masked = (p[1] & 0x80) != 0;
    std::uint64_t len = p[1] & 0x7F;
    std::size_t head = 2;
    if (len == 126) {
      if (have < 4) return true;
      len = (std::uint64_t{p[2]} << 8) | p[3];
      head = 4;
    } else if (len == 127) {
      if (have < 10) return true;
      len = 0;
      for (int i = 0; i < 8; ++i) len = (len << 8) | p[2 + i];
      head = 10;
    }
    // Clients must mask (RFC 6455 5.1); control frames are at most 125 bytes.
    if (!masked || len > options_.max_client_frame || ((opcode & 0x08) && len > 125)) return false;
    if (have < head + 4 + len) return true;
    std::string payload(c.in.data() + head + 4, len);
    for (std::size_t i = 0; i < len; ++i) payload[i] = static_cast<char>(payload[i] ^ p[head + (i & 3)]);
    c.in.erase(0, head + 4 + len);
    if (opcode == 0x8) {  // close: echo it, then hang up
      queue(c, websocket_frame(payload.substr(0, std::min<std::size_t>(payload.size(), 2)), 0x8));
      c.closing = true;
      return true;
    }
    if (opcode == 0x9) {
      ++stats_.pings;
      queue(c, websocket_frame(payload, 0xA));
    }
    // 0x0/0x1/0x2 (data from the browser) and 0xA (pong): nothing to do.
  }
}

void WebSocketServer::poll() {
  accept_all();
  const auto now = std::chrono::steady_clock::now();
  for (Client& c : clients_) {
    if (c.fd < 0) continue;
    if (!c.upgraded && !c.closing &&
        now - c.accepted > std::chrono::duration<double>(options_.handshake_timeout_s)) {
      ++stats_.rejected;
      close_client(c);
      continue;
    }
    bool ok = c.closing || read_client(c);
    if (ok && !c.closing) ok = c.upgraded ? client_frames(c) : handshake(c);
    if (ok && !c.closing && c.upgraded) ok = client_frames(c);  // frames sent right behind the request
    if (ok) ok = flush(c);
    if (!ok || (c.closing && c.out.empty())) close_client(c);
  }
  std::erase_if(clients_, [](const Client& c) { return c.fd < 0; });
}

int WebSocketServer::broadcast(std::string_view text) {
  ++stats_.messages;
  const auto frame = websocket_frame(text);
  int got = 0;
  for (Client& c : clients_) {
    if (c.fd < 0 || !c.upgraded || c.closing) continue;
    // Only whole messages are skipped, so the stream stays well framed.
    if (!flush(c)) {
      close_client(c);
      continue;
    }
    if (c.out.size() + frame.size() > options_.max_queued_bytes || !c.out.empty()) {
      ++stats_.dropped;
      continue;
    }
    queue(c, frame);
    ++stats_.sent;
    ++got;
    if (!flush(c)) close_client(c);
  }
  std::erase_if(clients_, [](const Client& c) { return c.fd < 0; });
  return got;
}

}  // namespace omc::stream
