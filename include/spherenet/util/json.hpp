// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The project's JSON helpers: the one string escape the hand-written JSON outputs share, and the one
// reader, for flat objects (the model metadata contract is flat on purpose).
#include <map>
#include <string>

namespace spherenet {

/// Escapes quotes, backslashes and control characters for use inside a JSON string literal.
inline std::string json_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      static const char* hex = "0123456789abcdef";
      out += "\\u00";
      out += hex[(c >> 4) & 0xF];
      out += hex[c & 0xF];
    } else {
      out += c;
    }
  }
  return out;
}

/// A value of a flat JSON object: a number, a string, true/false or null.
struct JsonValue {
  enum Kind { kNumber, kString, kBool, kNull } kind = kNull;
  double number = 0.0;
  std::string text;
  bool boolean = false;
};
using JsonObject = std::map<std::string, JsonValue>;

/// Parses one object of "key": value pairs (no nesting, no arrays). Throws std::runtime_error naming
/// the offset for anything else. \u escapes are kept verbatim (the metadata is ASCII).
JsonObject parse_flat_json(const std::string& text);

}  // namespace spherenet
