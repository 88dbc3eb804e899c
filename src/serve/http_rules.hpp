// trg serve: the rules the server applies to what a client sends, as plain functions (no
// sockets), so that each is tested on its own: which Host names are ours, which addresses are
// loopback, tokens, static file paths, MIME types, bounded JSON parsing and quoting untrusted
// text back in messages and the access log.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace trg::serve::rules {

/// True for an IP literal in 127.0.0.0/8, ::1 or ::ffff:127.x.y.z. Names (even "localhost")
/// and malformed text give false: the server decides on the address it actually bound.
bool is_loopback_address(std::string_view ip);

/// The host part of a Host header value (or of an Origin's authority): "name" of "name:port",
/// "[v6]" of "[v6]:port", lower-cased, a trailing dot removed. nullopt when malformed (empty,
/// a port that is not digits, more than one colon outside brackets, bytes a host cannot have).
std::optional<std::string> host_of(std::string_view host_header);

/// The Host names (and IP literals) a request may name: localhost, 127.0.0.1, [::1], the listen
/// address and the names the user allowed. IP literals equal to the address the connection
/// arrived on are allowed too (a browser only sends an IP literal as Host when the page's own
/// URL is that address; DNS rebinding needs a name).
class HostPolicy {
 public:
  HostPolicy(const std::string& listen_host, const std::vector<std::string>& allowed);
  /// `host` as host_of() gives it; `local_ip` the connection's local address (may be empty).
  bool allows(const std::string& host, const std::string& local_ip) const;

 private:
  std::vector<std::string> names_;
};

/// The host of an Origin header ("http://name:port"); nullopt for "null", other schemes than
/// http/https, or a malformed value.
std::optional<std::string> origin_host(std::string_view origin);

/// Equal without an early exit on the first differing byte (the time depends on the lengths
/// only), for comparing access tokens.
bool tokens_equal(std::string_view a, std::string_view b);
/// 128 bits from the kernel's CSPRNG (getrandom), as 32 hex digits. Throws std::runtime_error
/// when the kernel cannot give them.
std::string random_token();
/// Why a token given by the user is not acceptable (empty string: it is fine): at least 16
/// characters, from [A-Za-z0-9._~+/=-] (they go into an HTTP header and a URL unchanged).
std::string token_problem(std::string_view token);

/// The value of query parameter `name` in `query` (the part after '?'), percent-decoded;
/// nullopt when absent. '+' is a space.
std::optional<std::string> query_param(std::string_view query, std::string_view name);

/// A static file request path ("/a/b.js") checked and decoded into a relative path
/// ("a/b.js"; "" for "/"), or nullopt with `why` set: percent-decoding errors, NUL or any
/// control byte, backslashes, "." or ".." segments, and paths over 1024 bytes are refused.
std::optional<std::string> static_relative_path(std::string_view path, std::string* why);

/// The Content-Type for a file name, by its extension, from a small fixed table
/// (application/octet-stream for anything else).
const char* mime_type(std::string_view filename);

/// At most `max_bytes` of `s`, cut on a UTF-8 character boundary, with "..." when cut; for
/// quoting untrusted text in messages. Invalid UTF-8 is left for the JSON dump to replace.
std::string excerpt(std::string_view s, std::size_t max_bytes = 40);
/// A JSON value as at most `max_bytes` of its text (see excerpt). The value must come from
/// parse_json (bounded depth), so that dumping it cannot recurse deeply.
std::string excerpt_json(const nlohmann::json& v, std::size_t max_bytes = 40);

/// JSON text; bytes that are not UTF-8 become U+FFFD instead of throwing.
std::string dump(const nlohmann::json& j);

/// Thrown by parse_json: the text is not JSON, or nests deeper than allowed.
struct JsonError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
/// Parses `text` with arrays and objects nested at most `max_depth` deep (the top level is
/// depth 1), wherever they are; JsonError naming the problem otherwise.
nlohmann::json parse_json(std::string_view text, int max_depth = 64);

/// A request target for the access log: the value of a `token` query parameter replaced by
/// "***", bytes outside printable ASCII as \xNN, at most 200 bytes.
std::string log_target(std::string_view target);

}  // namespace trg::serve::rules
