// trg: the one way JSON becomes text in every output (files, HTTP answers, ROS messages).
// Strings reaching JSON come from users and files (map paths, names, messages quoting input)
// and need not be UTF-8; nlohmann::json::dump throws type_error.316 on invalid UTF-8 by default,
// which left a 0-byte run.json after a whole simulation. Here every invalid byte becomes U+FFFD.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace trg {

/// `j` as JSON text, `indent` as nlohmann's dump (-1: one line), invalid UTF-8 replaced by U+FFFD.
inline std::string json_text(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace trg
