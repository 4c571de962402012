// SPDX-License-Identifier: BSD-3-Clause
// Our own PLY reader (ascii, binary little- and big-endian). The vertex element's x, y, z are read in
// double whatever their type; for a cloud other elements (faces, ...) are skipped, for a mesh the face
// element's vertex lists are kept, fanned into triangles. Counts are checked against the
// bytes the file really has before anything is allocated, so a 100-byte header claiming 10^9 vertices
// fails at once.
#include "field_reader.hpp"

#include <array>
#include <cctype>
#include <cmath>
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

// The next header line (without "\r\n"), split into words; `pos` moves past it.
std::vector<std::string> next_header_line(const MalformedFile& fail, const std::string& bytes, std::size_t& pos,
                                          std::string& line) {
  if (pos >= bytes.size()) fail("no end_header");
  const std::size_t eol = bytes.find('\n', pos);
  line = bytes.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos);
  pos = eol == std::string::npos ? bytes.size() : eol + 1;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::istringstream is(line);
  std::vector<std::string> w;
  for (std::string s; is >> s;) w.push_back(s);
  return w;
}

PlyHeader::Format ply_format(const MalformedFile& fail, const std::string& name) {
  if (name == "ascii") return PlyHeader::kAscii;
  if (name == "binary_little_endian") return PlyHeader::kBinaryLittle;
  if (name == "binary_big_endian") return PlyHeader::kBinaryBig;
  fail("format '" + printable(name) + "'");
}

// An "element" or "property" line into `h`; false if the line is neither.
bool add_declaration(const MalformedFile& fail, const std::vector<std::string>& w, PlyHeader& h) {
  if (w[0] == "element" && w.size() == 3) {
    if (w[2].empty() || w[2].size() > 12 || w[2].find_first_not_of("0123456789") != std::string::npos)
      fail("element count '" + printable(w[2]) + "' is not a count");
    h.elements.push_back(PlyElement{w[1], std::stoull(w[2]), {}});
    return true;
  }
  if (w[0] != "property" || h.elements.empty()) return false;
  if (w.size() == 3) {
    h.elements.back().properties.push_back(PlyProperty{w[2], ply_type(fail, w[1])});
    return true;
  }
  if (w.size() == 5 && w[1] == "list") {
    h.elements.back().properties.push_back(PlyProperty{w[4], ply_type(fail, w[3]), true, ply_type(fail, w[2])});
    return true;
  }
  return false;
}

PlyHeader parse_header(const MalformedFile& fail, const std::string& bytes) {
  PlyHeader h;
  std::size_t pos = 0;
  std::string line;
  const auto first = next_header_line(fail, bytes, pos, line);
  if (first.size() != 1 || first[0] != "ply") fail("the first line is not 'ply' (not a PLY file?)");
  bool have_format = false;
  for (int line_no = 1;; ++line_no) {
    if (line_no > 10000) fail("no end_header");
    const auto w = next_header_line(fail, bytes, pos, line);
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format" && w.size() == 3) {
      h.format = ply_format(fail, w[1]);
      have_format = true;
    } else if (!add_declaration(fail, w, h)) {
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

// One element instance's properties in order (lists: count, then items), returning the scalars; the
// items of the list property `list` (if any) go to `items`.
void read_row(BodyReader& body, const PlyElement& e, std::vector<double>& scalars, int list = -1,
              std::vector<double>* items = nullptr) {
  scalars.clear();
  if (items != nullptr) items->clear();
  for (std::size_t i = 0; i < e.properties.size(); ++i) {
    const PlyProperty& prop = e.properties[i];
    if (!prop.is_list) {
      scalars.push_back(body.scalar(prop.type));
      continue;
    }
    const double count = body.scalar(prop.count_type);
    if (!(count >= 0) || count > 1e6) body.fail("list length " + std::to_string(count));
    for (int k = 0; k < static_cast<int>(count); ++k) {
      const double v = body.scalar(prop.type);
      if (static_cast<int>(i) == list) items->push_back(v);
    }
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

// The columns of x, y and z in the vertex element.
std::array<int, 3> xyz_columns(const MalformedFile& fail, const PlyElement& e) {
  std::array<int, 3> index = {-1, -1, -1};
  for (std::size_t i = 0; i < e.properties.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (e.properties[i].name == std::string(1, "xyz"[k]) && !e.properties[i].is_list) index[k] = static_cast<int>(i);
  for (int k = 0; k < 3; ++k)
    if (index[k] < 0) fail(std::string("no '") + "xyz"[k] + "' property in the vertex element");
  return index;
}

// The smallest row the encoding allows: a PLY that claims more rows than its body can hold is a lie.
void check_count_fits(const MalformedFile& fail, const BodyReader& body, const PlyElement& e, const char* what) {
  const std::uint64_t min_row = body.binary() && e.fixed_size() ? e.row_bytes() : 2 * e.properties.size();
  if (min_row > 0 && e.count > body.remaining() / min_row + 1)
    fail("truncated: " + std::to_string(e.count) + " " + what + " cannot fit in " + std::to_string(body.remaining()) +
         " bytes");
}

// The face element's polygon list: "vertex_indices" (or "vertex_index"); -1 if it has none.
int face_list_column(const PlyElement& e) {
  for (std::size_t i = 0; i < e.properties.size(); ++i)
    if (e.properties[i].is_list && (e.properties[i].name == "vertex_indices" || e.properties[i].name == "vertex_index"))
      return static_cast<int>(i);
  return -1;
}

// One polygon, fanned into triangles (0 k k+1); its indices are checked once all vertices are read.
void add_polygon(const MalformedFile& fail, const std::vector<double>& polygon, RawMesh& mesh) {
  if (polygon.size() < 3) fail("a face with fewer than 3 vertices");
  for (const double v : polygon)
    if (!(v >= 0) || v > 2147483647.0 || std::floor(v) != v)
      fail("face index " + std::to_string(v) + " is not an index");
  for (std::size_t k = 1; k + 1 < polygon.size(); ++k)
    mesh.triangles.push_back(
        {static_cast<int>(polygon[0]), static_cast<int>(polygon[k]), static_cast<int>(polygon[k + 1])});
}

void read_mesh_faces(const MalformedFile& fail, BodyReader& body, const PlyElement& e, RawMesh& mesh) {
  const int list = face_list_column(e);
  if (list < 0) {
    skip_element(body, e);
    return;
  }
  check_count_fits(fail, body, e, "faces");
  std::vector<double> row, polygon;
  for (std::uint64_t i = 0; i < e.count; ++i) {
    read_row(body, e, row, list, &polygon);
    add_polygon(fail, polygon, mesh);
  }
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
    const std::array<int, 3> index = xyz_columns(fail, e);
    check_count_fits(fail, body, e, "vertices");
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

RawMesh read_ply_mesh(const std::string& path, const std::string& bytes) {
  const MalformedFile fail(path, "PLY");
  const PlyHeader h = parse_header(fail, bytes);
  BodyReader body(fail, bytes, h);
  RawMesh mesh;
  bool have_vertices = false;
  for (const PlyElement& e : h.elements) {
    if (e.name == "vertex" && !have_vertices) {
      const std::array<int, 3> index = xyz_columns(fail, e);
      check_count_fits(fail, body, e, "vertices");
      mesh.vertices.reserve(static_cast<std::size_t>(e.count));
      std::vector<double> row;
      for (std::uint64_t i = 0; i < e.count; ++i) {
        read_row(body, e, row);
        mesh.vertices.emplace_back(row[index[0]], row[index[1]], row[index[2]]);  // kept as they are: faces index them
      }
      have_vertices = true;
    } else if (e.name == "face") {
      read_mesh_faces(fail, body, e, mesh);
    } else {
      skip_element(body, e);
    }
  }
  if (!have_vertices) fail("no vertex element");
  for (const auto& t : mesh.triangles)
    for (const int v : t)
      if (static_cast<std::size_t>(v) >= mesh.vertices.size())
        fail("face index " + std::to_string(v) + " out of range (" + std::to_string(mesh.vertices.size()) +
             " vertices)");
  return mesh;
}

}  // namespace spherenet::io_detail
