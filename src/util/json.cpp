// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/util/json.hpp>

#include <cctype>
#include <cstdlib>
#include <stdexcept>

namespace spherenet {
namespace {

class FlatJsonParser {
 public:
  explicit FlatJsonParser(const std::string& s) : s_(s) {}

  JsonObject parse() {
    JsonObject obj;
    expect('{');
    skip_ws();
    if (peek() == '}') {
      ++i_;
    } else {
      for (;;) {
        skip_ws();
        std::string key = parse_string();
        expect(':');
        obj[key] = parse_value();
        skip_ws();
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect('}');
        break;
      }
    }
    skip_ws();
    if (i_ != s_.size()) fail("trailing characters after the object");
    return obj;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(what + " at offset " + std::to_string(i_));
  }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void skip_ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  void expect(char c) {
    skip_ws();
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  bool consume(const char* word) {
    const std::string w(word);
    if (s_.compare(i_, w.size(), w) != 0) return false;
    i_ += w.size();
    return true;
  }
  std::string parse_string() {
    expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\\') {
        if (i_ >= s_.size()) fail("unterminated escape");
        const char e = s_[i_++];
        switch (e) {
          case '"':
          case '\\':
          case '/': out += e; break;
          case 'n': out += '\n'; break;
          case 't': out += '\t'; break;
          case 'r': out += '\r'; break;
          case 'b': out += '\b'; break;
          case 'f': out += '\f'; break;
          case 'u':  // metadata is ASCII; keep the escape verbatim rather than decode UTF-16
            if (i_ + 4 > s_.size()) fail("short \\u escape");
            out += "\\u" + s_.substr(i_, 4);
            i_ += 4;
            break;
          default: fail("bad escape");
        }
      } else {
        out += c;
      }
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return out;
  }
  JsonValue parse_value() {
    skip_ws();
    JsonValue v;
    const char c = peek();
    if (c == '"') {
      v.kind = JsonValue::kString;
      v.text = parse_string();
    } else if (consume("true")) {
      v.kind = JsonValue::kBool;
      v.boolean = true;
    } else if (consume("false")) {
      v.kind = JsonValue::kBool;
    } else if (consume("null")) {
      v.kind = JsonValue::kNull;
    } else if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) {
      const char* begin = s_.c_str() + i_;
      char* end = nullptr;
      v.kind = JsonValue::kNumber;
      v.number = std::strtod(begin, &end);
      if (end == begin) fail("bad number");
      i_ += static_cast<size_t>(end - begin);
    } else {
      fail("unsupported value (only numbers, strings, bools and null; no nesting)");
    }
    return v;
  }

  const std::string& s_;
  size_t i_ = 0;
};

}  // namespace

JsonObject parse_flat_json(const std::string& text) { return FlatJsonParser(text).parse(); }

}  // namespace spherenet
