// SPDX-License-Identifier: BSD-3-Clause
// Mesh reader for OFF / COFF (small on purpose: it only has to read the real meshes shipped in
// ../shared/data) and PLY (the library's reader, io/cloud_io.hpp read_mesh).
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/synth/mesh.hpp>
#include <spherenet/types.hpp>

#include <algorithm>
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

// The library's PLY reader (the cloud reader's header and size checks), in the generator's types.
TriangleMesh read_ply(const std::string& path) {
  const RawMesh raw = read_mesh(path);
  TriangleMesh m;
  m.vertices.reserve(raw.vertices.size());
  for (const auto& v : raw.vertices) m.vertices.push_back(v.cast<float>());
  m.faces.reserve(raw.triangles.size());
  for (const auto& t : raw.triangles) m.faces.emplace_back(t[0], t[1], t[2]);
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
