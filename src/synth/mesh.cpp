// SPDX-License-Identifier: BSD-3-Clause
// Mesh reader for OFF / COFF and PLY (ascii, binary_little_endian): vertex x y z (+ ignored properties) and a
// face list. Small on purpose: it only has to read the real meshes shipped in ../shared/data.
#include <spherenet/synth/mesh.hpp>
#include <spherenet/types.hpp>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace spherenet::synth {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw InputError("mesh '" + path + "': " + why);
}

void add_polygon(TriangleMesh& m, const std::vector<long>& idx, const std::string& path) {
  if (idx.size() < 3) fail(path, "face with fewer than 3 vertices");
  const long nv = static_cast<long>(m.vertices.size());
  for (long i : idx)
    if (i < 0 || i >= nv) fail(path, "face index " + std::to_string(i) + " out of range");
  for (std::size_t k = 1; k + 1 < idx.size(); ++k)  // fan triangulation
    m.faces.emplace_back(static_cast<int>(idx[0]), static_cast<int>(idx[k]), static_cast<int>(idx[k + 1]));
}

// Next line that is neither blank nor a comment.
bool content_line(std::istream& in, std::string& line) {
  while (std::getline(in, line)) {
    const auto p = line.find_first_not_of(" \t\r");
    if (p == std::string::npos || line[p] == '#') continue;
    return true;
  }
  return false;
}

TriangleMesh read_off(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open");
  std::string line;
  if (!content_line(in, line)) fail(path, "empty file");
  std::istringstream head(line);
  std::string magic;
  head >> magic;
  if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF") fail(path, "not an OFF file");
  long nv = -1, nf = -1;
  if (!(head >> nv)) {  // counts on the next line
    if (!content_line(in, line)) fail(path, "missing counts");
    std::istringstream c(line);
    c >> nv >> nf;
  } else {
    head >> nf;
  }
  if (nv <= 0 || nf < 0) fail(path, "bad vertex / face counts");
  TriangleMesh m;
  m.vertices.reserve(nv);
  for (long i = 0; i < nv; ++i) {
    if (!content_line(in, line)) fail(path, "truncated vertex list");
    std::istringstream s(line);
    float x, y, z;
    if (!(s >> x >> y >> z)) fail(path, "bad vertex line " + std::to_string(i));
    m.vertices.emplace_back(x, y, z);
  }
  std::vector<long> idx;
  for (long f = 0; f < nf; ++f) {
    if (!content_line(in, line)) fail(path, "truncated face list");
    std::istringstream s(line);
    long n = 0;
    s >> n;
    idx.resize(std::max(0L, n));
    for (long k = 0; k < n; ++k)
      if (!(s >> idx[k])) fail(path, "bad face line " + std::to_string(f));
    add_polygon(m, idx, path);
  }
  return m;
}

struct PlyProperty {
  std::string name, type, count_type;  // count_type non-empty for lists
};
struct PlyElement {
  std::string name;
  long count = 0;
  std::vector<PlyProperty> props;
};

int type_size(const std::string& t, const std::string& path) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  fail(path, "unknown PLY type '" + t + "'");
}

double read_binary(std::istream& in, const std::string& t, const std::string& path) {
  char buf[8];
  const int n = type_size(t, path);
  if (!in.read(buf, n)) fail(path, "truncated binary data");
  if (t == "char" || t == "int8") return static_cast<signed char>(buf[0]);
  if (t == "uchar" || t == "uint8") return static_cast<unsigned char>(buf[0]);
  if (t == "short" || t == "int16") {
    std::int16_t v;
    std::memcpy(&v, buf, 2);
    return v;
  }
  if (t == "ushort" || t == "uint16") {
    std::uint16_t v;
    std::memcpy(&v, buf, 2);
    return v;
  }
  if (t == "int" || t == "int32") {
    std::int32_t v;
    std::memcpy(&v, buf, 4);
    return v;
  }
  if (t == "uint" || t == "uint32") {
    std::uint32_t v;
    std::memcpy(&v, buf, 4);
    return v;
  }
  if (t == "float" || t == "float32") {
    float v;
    std::memcpy(&v, buf, 4);
    return v;
  }
  double v;
  std::memcpy(&v, buf, 8);
  return v;
}

TriangleMesh read_ply(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  std::string line, format;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) fail(path, "not a PLY file");
  std::vector<PlyElement> elements;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "format")
      s >> format;
    else if (key == "element") {
      PlyElement e;
      s >> e.name >> e.count;
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) fail(path, "property before element");
      PlyProperty p;
      s >> p.type;
      if (p.type == "list") s >> p.count_type >> p.type;
      s >> p.name;
      elements.back().props.push_back(p);
    } else if (key == "end_header")
      break;
  }
  if (format != "ascii" && format != "binary_little_endian")
    fail(path, "unsupported PLY format '" + format + "' (ascii or binary_little_endian)");
  const bool ascii = format == "ascii";
  TriangleMesh m;
  std::vector<long> idx;
  for (const auto& e : elements) {
    int ix = -1, iy = -1, iz = -1, iface = -1;
    for (int k = 0; k < static_cast<int>(e.props.size()); ++k) {
      const auto& n = e.props[k].name;
      if (n == "x")
        ix = k;
      else if (n == "y")
        iy = k;
      else if (n == "z")
        iz = k;
      if (!e.props[k].count_type.empty() && (n == "vertex_indices" || n == "vertex_index")) iface = k;
    }
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    if (is_vertex && (ix < 0 || iy < 0 || iz < 0)) fail(path, "vertex element without x y z");
    std::vector<double> vals(e.props.size());
    for (long r = 0; r < e.count; ++r) {
      std::istringstream row;
      if (ascii) {
        if (!std::getline(in, line)) fail(path, "truncated " + e.name + " data");
        row.str(line);
      }
      std::istream& src = ascii ? static_cast<std::istream&>(row) : in;
      for (int k = 0; k < static_cast<int>(e.props.size()); ++k) {
        const auto& p = e.props[k];
        auto value = [&](const std::string& t) {
          double v = 0;
          if (ascii) {
            if (!(src >> v)) fail(path, "bad ascii " + e.name + " row " + std::to_string(r));
          } else
            v = read_binary(src, t, path);
          return v;
        };
        if (p.count_type.empty()) {
          vals[k] = value(p.type);
          continue;
        }
        const long n = static_cast<long>(value(p.count_type));
        if (n < 0 || n > 1000) fail(path, "bad list length");
        if (k == iface) idx.resize(n);
        for (long q = 0; q < n; ++q) {
          const double v = value(p.type);
          if (k == iface) idx[q] = static_cast<long>(v);
        }
      }
      if (is_vertex) m.vertices.emplace_back(vals[ix], vals[iy], vals[iz]);
      if (is_face && iface >= 0) add_polygon(m, idx, path);
    }
  }
  return m;
}

}  // namespace

TriangleMesh load_mesh(const std::string& path) {
  namespace fs = std::filesystem;
  if (!fs::exists(path)) fail(path, "file not found");
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  TriangleMesh m;
  if (ext == ".off")
    m = read_off(path);
  else if (ext == ".ply")
    m = read_ply(path);
  else
    fail(path, "unknown mesh extension '" + ext + "' (.off or .ply)");
  if (m.faces.empty()) fail(path, "mesh has no faces");
  for (const auto& v : m.vertices)
    if (!v.allFinite()) fail(path, "non-finite vertex");
  m.name = fs::path(path).stem().string();
  return m;
}

void normalize_mesh(TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return;
  Eigen::Vector3f lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Eigen::Vector3f c = 0.5f * (lo + hi);
  const float s = (hi - lo).maxCoeff();
  const float inv = s > 0 ? 1.f / s : 1.f;
  for (auto& v : mesh.vertices) v = (v - c) * inv;
}

std::vector<std::string> find_object_meshes(const std::string& data_dir) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  std::error_code ec;
  const fs::path cgal = fs::path(data_dir) / "libcgal-demo" / "meshes";
  if (fs::is_directory(cgal, ec)) {
    for (const auto& e : fs::directory_iterator(cgal, ec)) {
      if (e.path().extension() != ".off") continue;
      // kitten.off is a point set (0 faces); cheap header check instead of a full parse.
      std::ifstream in(e.path());
      std::string magic;
      long nv = 0, nf = 0;
      in >> magic >> nv >> nf;
      if (nf > 0) out.push_back(e.path().string());
    }
  }
  const fs::path bunny = fs::path(data_dir) / "stanford_bunny" / "reconstruction" / "bun_zipper.ply";
  if (fs::exists(bunny, ec)) out.push_back(bunny.string());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace spherenet::synth
