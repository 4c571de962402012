// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/util/text.hpp>

namespace spherenet {

std::string printable(const std::string& text, std::size_t max_chars) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < max_chars; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 0xF];
    }
  }
  if (text.size() > max_chars) out += "...";
  return out;
}

}  // namespace spherenet
