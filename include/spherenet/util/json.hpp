// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The project's JSON helpers (nlohmann-json behind them, in src/util/json.cpp): string literals for the
// outputs whose line layout other code reads (the synth manifests, the patch index), the number rounding
// the reports have always used, and the reader for flat objects (the model metadata contract is flat on
// purpose).
#include <map>
#include <string>

namespace spherenet {

/// `s` as a JSON string literal, quotes included: quotes, backslashes and control characters escaped,
/// bytes that are not UTF-8 replaced by U+FFFD.
std::string json_quoted(const std::string& s);

/// `v` rounded to `digits` significant digits (what "%.6g" prints), so that a JSON writer that prints
/// the shortest exact text gives the same numbers as the printf-based outputs did.
double round_significant(double v, int digits);

/// A value of a flat JSON object: a number, a string, true/false or null.
struct JsonValue {
  enum Kind { kNumber, kString, kBool, kNull } kind = kNull;
  double number = 0.0;
  std::string text;
  bool boolean = false;
};
using JsonObject = std::map<std::string, JsonValue>;

/// Parses one JSON object whose values are numbers, strings, booleans or null (no nesting, no arrays).
/// Throws std::runtime_error for anything else, naming the offset of a syntax error.
JsonObject parse_flat_json(const std::string& text);

}  // namespace spherenet
