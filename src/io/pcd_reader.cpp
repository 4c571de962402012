// SPDX-License-Identifier: BSD-3-Clause
// Our own PCD reader (ascii, binary, binary_compressed). PCL 1.13's reader crashes on headers with
// empty FIELDS and allocates whatever POINTS claims, so the header is validated here and every count is
// checked against the bytes the file really has before anything is allocated.
#include "field_reader.hpp"

#include <cctype>
#include <limits>
#include <map>
#include <sstream>

namespace spherenet::io_detail {
namespace {

struct PcdField {
  std::string name;
  std::size_t size = 0;
  char type = '?';  // I, U or F
  std::size_t count = 1;
  std::size_t offset = 0;  // bytes from the start of a point (binary) or value index (ascii)
  ScalarType scalar = ScalarType::Float32;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  std::string data;      // ascii | binary | binary_compressed
  std::size_t body = 0;  // offset of the first data byte
  std::size_t point_step = 0;
  std::size_t values_per_point = 0;
  int x = -1, y = -1, z = -1;  // field indices
};

std::vector<std::string> words(const std::string& line) {
  std::istringstream is(line);
  std::vector<std::string> out;
  for (std::string w; is >> w;) out.push_back(w);
  return out;
}

std::uint64_t parse_count(const MalformedFile& fail, const std::string& key, const std::string& text) {
  if (text.empty() || text.size() > 12 || text.find_first_not_of("0123456789") != std::string::npos)
    fail(key + " '" + printable(text) + "' is not a count");
  return std::stoull(text);
}

ScalarType scalar_of(const MalformedFile& fail, const PcdField& f) {
  const std::map<std::pair<char, std::size_t>, ScalarType> types = {
      {{'I', 1}, ScalarType::Int8},   {{'U', 1}, ScalarType::UInt8},  {{'I', 2}, ScalarType::Int16},
      {{'U', 2}, ScalarType::UInt16}, {{'I', 4}, ScalarType::Int32},  {{'U', 4}, ScalarType::UInt32},
      {{'I', 8}, ScalarType::Int64},  {{'U', 8}, ScalarType::UInt64}, {{'F', 4}, ScalarType::Float32},
      {{'F', 8}, ScalarType::Float64}};
  const auto it = types.find({f.type, f.size});
  if (it == types.end())
    fail("field '" + printable(f.name) + "' has TYPE " + std::string(1, f.type) + " with SIZE " +
         std::to_string(f.size));
  return it->second;
}

// What the header lines say before they are checked against each other.
struct PcdLines {
  std::vector<std::string> sizes, types, counts;
  bool have_fields = false, have_width = false, have_points = false;
};

// One header line (its words: key, args) into `h` / `lines`.
void apply_header_line(const MalformedFile& fail, const std::vector<std::string>& w, const std::string& line,
                       PcdHeader& h, PcdLines& lines) {
  const std::string& key = w[0];
  const std::vector<std::string> args(w.begin() + 1, w.end());
  if (key == "VERSION" || key == "VIEWPOINT") return;  // any version with these keys; the viewpoint moves no point
  if (key == "FIELDS" || key == "COLUMNS") {
    lines.have_fields = true;
    for (const auto& name : args) h.fields.push_back(PcdField{name});
  } else if (key == "SIZE") {
    lines.sizes = args;
  } else if (key == "TYPE") {
    lines.types = args;
  } else if (key == "COUNT") {
    lines.counts = args;
  } else if (key == "WIDTH" && args.size() == 1) {
    h.width = parse_count(fail, key, args[0]);
    lines.have_width = true;
  } else if (key == "HEIGHT" && args.size() == 1) {
    h.height = parse_count(fail, key, args[0]);
  } else if (key == "POINTS" && args.size() == 1) {
    h.points = parse_count(fail, key, args[0]);
    lines.have_points = true;
  } else if (key == "DATA" && args.size() == 1) {
    h.data = args[0];
  } else {
    fail("unexpected header line '" + printable(line) + "' (not a PCD header?)");
  }
}

// The header lines up to and including DATA; h.body is then the first data byte.
PcdLines read_header_lines(const MalformedFile& fail, const std::string& bytes, PcdHeader& h) {
  PcdLines lines;
  std::size_t pos = 0;
  for (int line_no = 0; h.data.empty(); ++line_no) {
    if (pos >= bytes.size() || line_no > 1000) fail("no DATA line in the header");
    const std::size_t eol = bytes.find('\n', pos);
    const std::string line = bytes.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos);
    pos = eol == std::string::npos ? bytes.size() : eol + 1;
    const std::vector<std::string> w = words(line);
    if (w.empty() || w[0][0] == '#') continue;
    apply_header_line(fail, w, line, h, lines);
  }
  h.body = pos;
  return lines;
}

void check_header_lines(const MalformedFile& fail, const PcdLines& lines, PcdHeader& h) {
  if (!lines.have_fields || h.fields.empty()) fail("no FIELDS");
  if (lines.sizes.size() != h.fields.size() || lines.types.size() != h.fields.size())
    fail("FIELDS, SIZE and TYPE have different lengths");
  if (!lines.counts.empty() && lines.counts.size() != h.fields.size()) fail("FIELDS and COUNT have different lengths");
  if (!lines.have_width) fail("no WIDTH");
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    fail("DATA '" + printable(h.data) + "' (expected ascii, binary or binary_compressed)");
  const std::uint64_t organised = h.width * h.height;  // each < 1e12: no overflow
  if (!lines.have_points) h.points = organised;
  if (h.points != organised)
    fail("POINTS " + std::to_string(h.points) + " is not WIDTH x HEIGHT = " + std::to_string(organised));
}

// Each field's size, type, count and offset, and where x, y and z are.
void lay_out_fields(const MalformedFile& fail, const PcdLines& lines, PcdHeader& h) {
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    PcdField& f = h.fields[i];
    f.size = static_cast<std::size_t>(parse_count(fail, "SIZE", lines.sizes[i]));
    if (lines.types[i].size() != 1) fail("TYPE '" + printable(lines.types[i]) + "'");
    f.type = lines.types[i][0];
    f.count = lines.counts.empty() ? 1 : static_cast<std::size_t>(parse_count(fail, "COUNT", lines.counts[i]));
    if (f.count == 0 || f.count > 100000)
      fail("COUNT " + std::to_string(f.count) + " of field '" + printable(f.name) + "'");
    f.scalar = scalar_of(fail, f);
    f.offset = h.data == "ascii" ? h.values_per_point : h.point_step;
    h.point_step += f.size * f.count;
    h.values_per_point += f.count;
    if (f.name == "x") h.x = static_cast<int>(i);
    if (f.name == "y") h.y = static_cast<int>(i);
    if (f.name == "z") h.z = static_cast<int>(i);
  }
  for (const auto& [index, name] : {std::pair{h.x, "x"}, {h.y, "y"}, {h.z, "z"}}) {
    if (index < 0) fail(std::string("no '") + name + "' field");
    if (h.fields[static_cast<std::size_t>(index)].count != 1) fail(std::string("field '") + name + "' has COUNT != 1");
  }
}

// Reads the header lines up to and including DATA and checks them against each other.
PcdHeader parse_header(const MalformedFile& fail, const std::string& bytes) {
  PcdHeader h;
  const PcdLines lines = read_header_lines(fail, bytes, h);
  check_header_lines(fail, lines, h);
  lay_out_fields(fail, lines, h);
  return h;
}

// LZF (liblzf's format, as PCL writes it), bounds-checked on both buffers. False on corrupt input.
bool lzf_decompress(const unsigned char* in, std::size_t in_len, unsigned char* out, std::size_t out_len) {
  std::size_t ip = 0, op = 0;
  while (ip < in_len) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (ip + len > in_len || op + len > out_len) return false;
      std::copy(in + ip, in + ip + len, out + op);
      ip += len;
      op += len;
    } else {  // back reference: length (3 bits, extended by a byte), distance (13 bits)
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_len) return false;
        len += in[ip++];
      }
      if (ip >= in_len) return false;
      const std::size_t distance = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (distance > op || op + len > out_len) return false;
      for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - distance];  // may overlap
    }
  }
  return op == out_len;
}

void read_ascii(const MalformedFile& fail, const PcdHeader& h, const std::string& bytes, CloudBuilder& cloud,
                std::vector<std::string>& warnings) {
  std::vector<double> values(h.values_per_point);
  const char* p = bytes.data() + h.body;
  const char* const end = bytes.data() + bytes.size();
  const auto next_token = [&](const char*& begin, const char*& stop) {
    while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
    begin = p;
    while (p < end && !std::isspace(static_cast<unsigned char>(*p))) ++p;
    stop = p;
    return begin != stop;
  };
  for (std::uint64_t i = 0; i < h.points; ++i) {
    for (std::size_t v = 0; v < h.values_per_point; ++v) {
      const char *begin = nullptr, *stop = nullptr;
      if (!next_token(begin, stop))
        fail("truncated: the body ends at point " + std::to_string(i) + " of " + std::to_string(h.points));
      if (!parse_number(begin, stop, values[v]))
        fail("point " + std::to_string(i) + ": '" + printable(std::string(begin, stop)) + "' is not a number");
    }
    cloud.add(values[h.fields[h.x].offset], values[h.fields[h.y].offset], values[h.fields[h.z].offset]);
  }
  const char *begin = nullptr, *stop = nullptr;
  if (next_token(begin, stop))
    warnings.push_back("the body holds more values than POINTS " + std::to_string(h.points) +
                       " points; the rest was ignored");
}

}  // namespace

RawCloud read_pcd(const std::string& path, const std::string& bytes) {
  const MalformedFile fail(path, "PCD");
  const PcdHeader h = parse_header(fail, bytes);
  const std::size_t available = bytes.size() - h.body;
  std::vector<std::string> warnings;
  if (h.data == "ascii") {
    // Every value takes at least two bytes ("0 "): a POINTS beyond that cannot be in the file.
    if (h.points > available / (2 * h.values_per_point) + 1)
      fail("truncated: POINTS " + std::to_string(h.points) + " cannot fit in " + std::to_string(available) + " bytes");
    CloudBuilder cloud(static_cast<std::size_t>(h.points));
    read_ascii(fail, h, bytes, cloud, warnings);
    RawCloud out = cloud.finish();
    out.warnings = warnings;
    return out;
  }
  const std::uint64_t needed = h.points * h.point_step;  // points < 1e12 * 1e5 * 8: fits in 64 bits
  std::string decompressed;
  const unsigned char* data = reinterpret_cast<const unsigned char*>(bytes.data()) + h.body;
  if (h.data == "binary") {
    if (needed > available)
      fail("truncated: POINTS " + std::to_string(h.points) + " need " + std::to_string(needed) +
           " bytes, the body has " + std::to_string(available));
    if (needed < available)
      warnings.push_back(std::to_string(available - needed) + " bytes after the POINTS " + std::to_string(h.points) +
                         " points were ignored");
  } else {
    if (available < 8) fail("truncated binary_compressed sizes");
    std::uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, data, 4);
    std::memcpy(&uncompressed, data + 4, 4);
    if (compressed > available - 8)
      fail("compressed size " + std::to_string(compressed) + " exceeds the " + std::to_string(available - 8) +
           " bytes left");
    if (uncompressed != needed)
      fail("uncompressed size " + std::to_string(uncompressed) +
           " is not POINTS x point size = " + std::to_string(needed));
    // LZF expands at most ~100x (a 3-byte back reference copies up to 264 bytes): anything more is a lie
    // told to make us allocate.
    if (needed > 100ull * compressed + 64)
      fail("uncompressed size " + std::to_string(needed) + " is impossible for " + std::to_string(compressed) +
           " compressed bytes");
    decompressed.resize(static_cast<std::size_t>(needed));
    if (needed > 0 && !lzf_decompress(data + 8, compressed, reinterpret_cast<unsigned char*>(decompressed.data()),
                                      decompressed.size()))
      fail("corrupt compressed data");
    data = reinterpret_cast<const unsigned char*>(decompressed.data());
  }
  CloudBuilder cloud(static_cast<std::size_t>(h.points));
  const bool soa = h.data == "binary_compressed";  // compressed bodies store each field's values together
  const auto value = [&](int field, std::uint64_t i) {
    const PcdField& f = h.fields[static_cast<std::size_t>(field)];
    const std::uint64_t at = soa ? f.offset * h.points + i * f.size : i * h.point_step + f.offset;
    return read_scalar(data + at, f.scalar, false);
  };
  for (std::uint64_t i = 0; i < h.points; ++i) cloud.add(value(h.x, i), value(h.y, i), value(h.z, i));
  RawCloud out = cloud.finish();
  out.warnings = warnings;
  return out;
}

}  // namespace spherenet::io_detail
