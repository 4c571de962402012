// SPDX-License-Identifier: BSD-3-Clause
// Our own PLY reader (ascii, binary little- and big-endian). The vertex element's x, y, z are read in
// double whatever their type; other elements (faces, ...) are skipped. Counts are checked against the
// bytes the file really has before anything is allocated, so a 100-byte header claiming 10^9 vertices
// fails at once.
#include "field_reader.hpp"

#include <cctype>
#include <map>
#include <sstream>

namespace spherenet::io_detail {
namespace {

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::Float32;
  bool is_list = false;
  ScalarType count_type = ScalarType::UInt8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  bool fixed_size() const {
    for (const auto& p : properties)
      if (p.is_list) return false;
    return true;
  }
  std::size_t row_bytes() const {  // fixed-size elements only
    std::size_t n = 0;
    for (const auto& p : properties) n += scalar_size(p.type);
    return n;
  }
};

struct PlyHeader {
  enum Format { kAscii, kBinaryLittle, kBinaryBig } format = kAscii;
  std::vector<PlyElement> elements;
  std::size_t body = 0;
};

ScalarType ply_type(const MalformedFile& fail, const std::string& name) {
  static const std::map<std::string, ScalarType> types = {
      {"char", ScalarType::Int8},      {"int8", ScalarType::Int8},       {"uchar", ScalarType::UInt8},
      {"uint8", ScalarType::UInt8},    {"short", ScalarType::Int16},     {"int16", ScalarType::Int16},
      {"ushort", ScalarType::UInt16},  {"uint16", ScalarType::UInt16},   {"int", ScalarType::Int32},
      {"int32", ScalarType::Int32},    {"uint", ScalarType::UInt32},     {"uint32", ScalarType::UInt32},
      {"float", ScalarType::Float32},  {"float32", ScalarType::Float32}, {"double", ScalarType::Float64},
      {"float64", ScalarType::Float64}};
  const auto it = types.find(name);
  if (it == types.end()) fail("unknown property type '" + printable(name) + "'");
  return it->second;
}

PlyHeader parse_header(const MalformedFile& fail, const std::string& bytes) {
  PlyHeader h;
  std::size_t pos = 0;
  bool have_format = false;
  for (int line_no = 0;; ++line_no) {
    if (pos >= bytes.size() || line_no > 10000) fail("no end_header");
    const std::size_t eol = bytes.find('\n', pos);
    std::string line = bytes.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos);
    pos = eol == std::string::npos ? bytes.size() : eol + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream is(line);
    std::vector<std::string> w;
    for (std::string s; is >> s;) w.push_back(s);
    if (line_no == 0) {
      if (w.size() != 1 || w[0] != "ply") fail("the first line is not 'ply' (not a PLY file?)");
      continue;
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format" && w.size() == 3) {
      if (w[1] == "ascii")
        h.format = PlyHeader::kAscii;
      else if (w[1] == "binary_little_endian")
        h.format = PlyHeader::kBinaryLittle;
      else if (w[1] == "binary_big_endian")
        h.format = PlyHeader::kBinaryBig;
      else
        fail("format '" + printable(w[1]) + "'");
      have_format = true;
    } else if (w[0] == "element" && w.size() == 3) {
      if (w[2].empty() || w[2].size() > 12 || w[2].find_first_not_of("0123456789") != std::string::npos)
        fail("element count '" + printable(w[2]) + "' is not a count");
      h.elements.push_back(PlyElement{w[1], std::stoull(w[2]), {}});
    } else if (w[0] == "property" && !h.elements.empty() && w.size() == 3) {
      h.elements.back().properties.push_back(PlyProperty{w[2], ply_type(fail, w[1])});
    } else if (w[0] == "property" && !h.elements.empty() && w.size() == 5 && w[1] == "list") {
      h.elements.back().properties.push_back(PlyProperty{w[4], ply_type(fail, w[3]), true, ply_type(fail, w[2])});
    } else {
      fail("unexpected header line '" + printable(line) + "'");
    }
  }
  if (!have_format) fail("no format line");
  h.body = pos;
  return h;
}

// Sequential reader over the body in any of the three encodings.
class BodyReader {
 public:
  BodyReader(const MalformedFile& fail, const std::string& bytes, const PlyHeader& h)
      : fail_(fail), p_(bytes.data() + h.body), end_(bytes.data() + bytes.size()), format_(h.format) {}

  double scalar(ScalarType t) {
    if (format_ == PlyHeader::kAscii) {
      while (p_ < end_ && std::isspace(static_cast<unsigned char>(*p_))) ++p_;
      const char* begin = p_;
      while (p_ < end_ && !std::isspace(static_cast<unsigned char>(*p_))) ++p_;
      if (begin == p_) fail_("truncated: the body ends before the last element");
      double v = 0.0;
      if (!parse_number(begin, p_, v)) fail_("'" + printable(std::string(begin, p_)) + "' is not a number");
      return v;
    }
    const std::size_t n = scalar_size(t);
    if (static_cast<std::size_t>(end_ - p_) < n) fail_("truncated: the body ends before the last element");
    const double v = read_scalar(reinterpret_cast<const unsigned char*>(p_), t, format_ == PlyHeader::kBinaryBig);
    p_ += n;
    return v;
  }
  void skip_bytes(std::uint64_t n) {
    if (static_cast<std::uint64_t>(end_ - p_) < n) fail_("truncated: the body ends before the last element");
    p_ += n;
  }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  bool binary() const { return format_ != PlyHeader::kAscii; }
  [[noreturn]] void fail(const std::string& why) const { fail_(why); }

 private:
  const MalformedFile& fail_;
  const char* p_;
  const char* end_;
  PlyHeader::Format format_;
};

// One element instance's properties in order (lists: count, then items), returning the scalars.
void read_row(BodyReader& body, const PlyElement& e, std::vector<double>& scalars) {
  scalars.clear();
  for (const auto& prop : e.properties) {
    if (!prop.is_list) {
      scalars.push_back(body.scalar(prop.type));
      continue;
    }
    const double count = body.scalar(prop.count_type);
    if (!(count >= 0) || count > 1e6) body.fail("list length " + std::to_string(count));
    for (int k = 0; k < static_cast<int>(count); ++k) body.scalar(prop.type);
    scalars.push_back(0.0);  // a list is no coordinate
  }
}

void skip_element(BodyReader& body, const PlyElement& e) {
  if (body.binary() && e.fixed_size()) {
    body.skip_bytes(e.count * e.row_bytes());
    return;
  }
  std::vector<double> scratch;
  for (std::uint64_t i = 0; i < e.count; ++i) read_row(body, e, scratch);
}

}  // namespace

RawCloud read_ply(const std::string& path, const std::string& bytes) {
  const MalformedFile fail(path, "PLY");
  const PlyHeader h = parse_header(fail, bytes);
  BodyReader body(fail, bytes, h);
  for (const PlyElement& e : h.elements) {
    if (e.name != "vertex") {
      skip_element(body, e);
      continue;
    }
    int index[3] = {-1, -1, -1};
    for (std::size_t i = 0; i < e.properties.size(); ++i)
      for (int k = 0; k < 3; ++k)
        if (e.properties[i].name == std::string(1, "xyz"[k]) && !e.properties[i].is_list)
          index[k] = static_cast<int>(i);
    for (int k = 0; k < 3; ++k)
      if (index[k] < 0) fail(std::string("no '") + "xyz"[k] + "' property in the vertex element");
    // The smallest row the encoding allows: a PLY that claims more rows than its body can hold is a lie.
    const std::uint64_t min_row = body.binary() && e.fixed_size() ? e.row_bytes() : 2 * e.properties.size();
    if (min_row > 0 && e.count > body.remaining() / min_row + 1)
      fail("truncated: " + std::to_string(e.count) + " vertices cannot fit in " + std::to_string(body.remaining()) +
           " bytes");
    CloudBuilder cloud(static_cast<std::size_t>(e.count));
    std::vector<double> row;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      read_row(body, e, row);
      cloud.add(row[index[0]], row[index[1]], row[index[2]]);
    }
    return cloud.finish();
  }
  fail("no vertex element");
}

}  // namespace spherenet::io_detail
