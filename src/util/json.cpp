// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/util/json.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace spherenet {

std::string json_quoted(const std::string& s) {
  return nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

double round_significant(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return std::strtod(buf, nullptr);
}

namespace {

JsonValue flat_value(const std::string& key, const nlohmann::json& j) {
  JsonValue v;
  if (j.is_number()) {
    v.kind = JsonValue::kNumber;
    v.number = j.get<double>();
  } else if (j.is_string()) {
    v.kind = JsonValue::kString;
    v.text = j.get<std::string>();
  } else if (j.is_boolean()) {
    v.kind = JsonValue::kBool;
    v.boolean = j.get<bool>();
  } else if (!j.is_null()) {
    throw std::runtime_error("key \"" + key +
                             "\": unsupported value (only numbers, strings, bools and null; no nesting)");
  }
  return v;
}

}  // namespace

JsonObject parse_flat_json(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::runtime_error("syntax error at offset " + std::to_string(e.byte));
  }
  if (!j.is_object()) throw std::runtime_error("not an object");
  JsonObject obj;
  for (const auto& [key, value] : j.items()) obj[key] = flat_value(key, value);
  return obj;
}

}  // namespace spherenet
