// trg serve's request rules (http_rules.hpp).
#include "serve/http_rules.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/random.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include "json_text.hpp"

namespace trg::serve::rules {

using nlohmann::json;

namespace {
char lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

bool is_digit(char c) { return c >= '0' && c <= '9'; }
bool is_alnum(char c) { return is_digit(c) || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }

/// An IPv4 or IPv6 literal (IPv6 without brackets) in one canonical text form, v4-mapped IPv6
/// as plain IPv4; nullopt when `s` is not an IP literal.
std::optional<std::string> canonical_ip(std::string_view s) {
  if (s.size() >= 2 && s.front() == '[' && s.back() == ']') s = s.substr(1, s.size() - 2);
  if (s.empty() || s.size() > 64) return std::nullopt;
  const std::string z(s);
  char out[INET6_ADDRSTRLEN] = {};
  in_addr v4{};
  if (inet_pton(AF_INET, z.c_str(), &v4) == 1) return std::string(inet_ntop(AF_INET, &v4, out, sizeof out));
  in6_addr v6{};
  if (inet_pton(AF_INET6, z.c_str(), &v6) != 1) return std::nullopt;
  if (IN6_IS_ADDR_V4MAPPED(&v6)) {
    std::memcpy(&v4, &v6.s6_addr[12], 4);
    return std::string(inet_ntop(AF_INET, &v4, out, sizeof out));
  }
  return "[" + std::string(inet_ntop(AF_INET6, &v6, out, sizeof out)) + "]";
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/// Percent-decoding; nullopt on a '%' not followed by two hex digits.
std::optional<std::string> percent_decode(std::string_view s, bool plus_is_space) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '%') {
      if (i + 2 >= s.size()) return std::nullopt;
      const int hi = hex_value(s[i + 1]), lo = hex_value(s[i + 2]);
      if (hi < 0 || lo < 0) return std::nullopt;
      out += static_cast<char>(hi * 16 + lo);
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}
}  // namespace

bool is_loopback_address(std::string_view ip) {
  const std::optional<std::string> c = canonical_ip(ip);
  if (!c) return false;
  if (c->front() == '[') return *c == "[::1]";
  return c->rfind("127.", 0) == 0;  // 127.0.0.0/8 (v4-mapped ones were made plain IPv4)
}

std::optional<std::string> host_of(std::string_view h) {
  if (h.empty() || h.size() > 255) return std::nullopt;
  std::string host;
  std::string_view rest;
  if (h.front() == '[') {
    const std::size_t close = h.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    for (char c : h.substr(1, close - 1))
      if (!(hex_value(c) >= 0 || c == ':' || c == '.')) return std::nullopt;
    host = std::string(h.substr(0, close + 1));
    rest = h.substr(close + 1);
  } else {
    const std::size_t colon = h.find(':');
    host = std::string(h.substr(0, colon));
    rest = colon == std::string_view::npos ? std::string_view{} : h.substr(colon);
    if (host.empty()) return std::nullopt;
    for (char c : host)
      if (!(is_alnum(c) || c == '-' || c == '.' || c == '_')) return std::nullopt;
  }
  if (!rest.empty()) {  // ":port", the port possibly empty (RFC 3986)
    if (rest.front() != ':' || rest.size() > 6) return std::nullopt;
    for (char c : rest.substr(1))
      if (!is_digit(c)) return std::nullopt;
  }
  std::transform(host.begin(), host.end(), host.begin(), lower);
  if (host.size() > 1 && host.back() == '.') host.pop_back();  // "localhost." is "localhost"
  if (const auto ip = canonical_ip(host)) return *ip;
  return host;
}

HostPolicy::HostPolicy(const std::string& listen_host, const std::vector<std::string>& allowed) {
  names_ = {"localhost", "127.0.0.1", "[::1]"};
  const auto add = [&](const std::string& name) {
    // a bare IPv6 literal ("::1") as the Host header writes it ("[::1]")
    const std::optional<std::string> ip = canonical_ip(name);
    const std::optional<std::string> h = ip ? ip : host_of(name);
    if (h && *h != "0.0.0.0" && *h != "[::]") names_.push_back(*h);  // wildcards name no host
  };
  add(listen_host);
  for (const std::string& a : allowed) add(a);
}

bool HostPolicy::allows(const std::string& host, const std::string& local_ip) const {
  if (std::find(names_.begin(), names_.end(), host) != names_.end()) return true;
  const std::optional<std::string> ip = canonical_ip(host), local = canonical_ip(local_ip);
  return ip && local && *ip == *local;
}

std::optional<std::string> origin_host(std::string_view o) {
  std::string_view rest;
  if (o.rfind("http://", 0) == 0)
    rest = o.substr(7);
  else if (o.rfind("https://", 0) == 0)
    rest = o.substr(8);
  else
    return std::nullopt;  // "null", file:, data:, ...
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  if (rest.find_first_of("/@?#") != std::string_view::npos) return std::nullopt;
  return host_of(rest);
}

bool tokens_equal(std::string_view a, std::string_view b) {
  // every byte of b is read whatever a holds; the lengths are not secret
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < b.size(); ++i) diff |= static_cast<unsigned char>(b[i] ^ (i < a.size() ? a[i] : 0));
  return diff == 0;
}

std::string random_token() {
  unsigned char raw[16];
  std::size_t got = 0;
  while (got < sizeof raw) {
    const ssize_t n = getrandom(raw + got, sizeof raw - got, 0);
    if (n > 0) {
      got += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      throw std::runtime_error(std::string("cannot draw an access token from the kernel's random source: ") + std::strerror(errno));
    }
  }
  static const char* hex = "0123456789abcdef";
  std::string t;
  for (unsigned char c : raw) {
    t += hex[c >> 4];
    t += hex[c & 15];
  }
  return t;
}

std::string token_problem(std::string_view t) {
  if (t.size() < 16) return "an access token needs at least 16 characters (got " + std::to_string(t.size()) + ")";
  if (t.size() > 256) return "an access token may have at most 256 characters";
  for (char c : t)
    if (!(is_alnum(c) || std::string_view("._~+/=-").find(c) != std::string_view::npos))
      return "an access token may only hold letters, digits and ._~+/=- (it goes into headers and URLs)";
  return {};
}

std::optional<std::string> query_param(std::string_view query, std::string_view name) {
  while (!query.empty()) {
    const std::size_t amp = query.find('&');
    const std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    const std::size_t eq = pair.find('=');
    const std::string_view key = pair.substr(0, eq), value = eq == std::string_view::npos ? std::string_view{} : pair.substr(eq + 1);
    if (key != name) continue;
    if (auto v = percent_decode(value, true)) return v;
    return std::string(value);  // malformed escapes: the raw text, which then fails validation
  }
  return std::nullopt;
}

std::optional<std::string> static_relative_path(std::string_view path, std::string* why) {
  const auto no = [&](const char* reason) -> std::optional<std::string> {
    if (why) *why = reason;
    return std::nullopt;
  };
  if (path.empty() || path.front() != '/') return no("the path must start with '/'");
  if (path.size() > 1024) return no("the path is longer than 1024 bytes");
  const std::optional<std::string> decoded = percent_decode(path, false);
  if (!decoded) return no("the path has a malformed %-escape");
  for (unsigned char c : *decoded) {
    if (c < 0x20 || c == 0x7f) return no("the path holds a control byte (NUL, newline, ...)");
    if (c == '\\') return no("the path holds a backslash");
  }
  std::string rel;
  std::string_view rest(*decoded);
  while (!rest.empty()) {
    const std::size_t slash = rest.find('/');
    const std::string_view seg = rest.substr(0, slash);
    rest = slash == std::string_view::npos ? std::string_view{} : rest.substr(slash + 1);
    if (seg.empty()) continue;
    if (seg == "." || seg == "..") return no("the path has a '.' or '..' segment");
    if (seg.front() == '.') return no("hidden files (names starting with '.') are not served");
    if (!rel.empty()) rel += '/';
    rel += seg;
  }
  return rel;
}

const char* mime_type(std::string_view filename) {
  const std::size_t dot = filename.rfind('.');
  if (dot == std::string_view::npos) return "application/octet-stream";
  std::string ext(filename.substr(dot + 1));
  std::transform(ext.begin(), ext.end(), ext.begin(), lower);
  static const std::pair<const char*, const char*> table[] = {
      {"html", "text/html; charset=utf-8"},
      {"htm", "text/html; charset=utf-8"},
      {"js", "text/javascript; charset=utf-8"},
      {"mjs", "text/javascript; charset=utf-8"},
      {"css", "text/css; charset=utf-8"},
      {"json", "application/json; charset=utf-8"},
      {"map", "application/json; charset=utf-8"},
      {"txt", "text/plain; charset=utf-8"},
      {"svg", "image/svg+xml"},
      {"png", "image/png"},
      {"jpg", "image/jpeg"},
      {"jpeg", "image/jpeg"},
      {"gif", "image/gif"},
      {"webp", "image/webp"},
      {"ico", "image/vnd.microsoft.icon"},
      {"wasm", "application/wasm"},
      {"woff", "font/woff"},
      {"woff2", "font/woff2"},
  };
  for (const auto& [e, type] : table)
    if (ext == e) return type;
  return "application/octet-stream";
}

std::string excerpt(std::string_view s, std::size_t max_bytes) {
  if (s.size() <= max_bytes) return std::string(s);
  std::size_t n = max_bytes;
  // back off continuation bytes (10xxxxxx) so that no character is cut in two
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;
  return std::string(s.substr(0, n)) + "...";
}

std::string excerpt_json(const json& v, std::size_t max_bytes) { return excerpt(std::string_view(dump(v)), max_bytes); }

std::string dump(const json& j) { return trg::json_text(j); }

json parse_json(std::string_view text, int max_depth) {
  struct TooDeep {};
  // the callback sees each array or object start with the depth of its parent (0 at the top)
  const json::parser_callback_t limit = [max_depth](int depth, json::parse_event_t event, json&) {
    if ((event == json::parse_event_t::array_start || event == json::parse_event_t::object_start) && depth >= max_depth)
      throw TooDeep{};
    return true;
  };
  try {
    return json::parse(text.begin(), text.end(), limit);
  } catch (const TooDeep&) {
    throw JsonError("arrays and objects nest deeper than " + std::to_string(max_depth) + " levels");
  } catch (const json::exception& e) {
    // nlohmann's message quotes the token it stopped at, which may be long: keep the start
    std::string what = e.what();
    const std::size_t close = what.find("] ");
    if (what.rfind("[json.exception.", 0) == 0 && close != std::string::npos) what = what.substr(close + 2);
    throw JsonError(excerpt(what, 160));
  }
}

std::string log_target(std::string_view target) {
  std::string t(target);
  const std::size_t q = t.find('?');
  if (q != std::string::npos) {
    std::string out = t.substr(0, q + 1);
    std::string_view query(t);
    query.remove_prefix(q + 1);
    bool first = true;
    while (!query.empty() || first) {
      const std::size_t amp = query.find('&');
      const std::string_view pair = query.substr(0, amp);
      query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
      if (!first) out += '&';
      out += (pair.substr(0, pair.find('=')) == "token") ? std::string("token=***") : std::string(pair);
      first = false;
      if (amp == std::string_view::npos) break;
    }
    t = std::move(out);
  }
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : t) {
    if (out.size() >= 200) {
      out += "...";
      break;
    }
    if (c < 0x20 || c >= 0x7f || c == '\\' || c == '"') {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

}  // namespace trg::serve::rules
