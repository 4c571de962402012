#include <spherenet/io/cloud_io.hpp>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace spherenet {
namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw InputError("cannot load '" + path + "': " + why);
}

void append_if_finite(LoadedCloud& out, float x, float y, float z) {
  if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z))
    out.points.emplace_back(x, y, z);
  else
    ++out.dropped_nonfinite;
}

// PCD and PLY both go through PCLPointCloud2 so that a file without x/y/z fields is an error rather
// than a cloud of zeros.
LoadedCloud load_with_pcl(const std::string& path, const std::string& ext) {
  pcl::PCLPointCloud2 blob;
  // PCL prints its own parse errors; ours are clearer and name the file, so keep PCL quiet.
  const auto verbosity = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  int rc = -1;
  try {
    if (ext == ".pcd") {
      pcl::PCDReader reader;
      rc = reader.read(path, blob);
    } else {
      pcl::PLYReader reader;
      rc = reader.read(path, blob);
    }
  } catch (const std::exception& e) {
    pcl::console::setVerbosityLevel(verbosity);
    fail(path, std::string("malformed file (") + e.what() + ")");
  }
  pcl::console::setVerbosityLevel(verbosity);
  if (rc < 0) fail(path, "malformed or truncated " + ext.substr(1) + " file");
  for (const char* field : {"x", "y", "z"}) {
    const bool has = std::any_of(blob.fields.begin(), blob.fields.end(),
                                 [&](const pcl::PCLPointField& f) { return f.name == field; });
    if (!has) fail(path, std::string("no '") + field + "' field");
  }
  const std::size_t expected = static_cast<std::size_t>(blob.width) * blob.height * blob.point_step;
  if (blob.data.size() < expected) fail(path, "truncated point data");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  LoadedCloud out;
  out.points.reserve(cloud.size());
  for (const auto& p : cloud.points) append_if_finite(out, p.x, p.y, p.z);
  return out;
}

LoadedCloud load_xyz_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open");
  LoadedCloud out;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    std::string tok[3];
    if (!(ls >> tok[0] >> tok[1] >> tok[2])) fail(path, "line " + std::to_string(line_no) + ": expected x y z");
    float v[3];
    for (int k = 0; k < 3; ++k) {
      char* end = nullptr;
      v[k] = std::strtof(tok[k].c_str(), &end);
      if (end == tok[k].c_str() || *end != '\0')
        fail(path, "line " + std::to_string(line_no) + ": '" + tok[k] + "' is not a number");
    }
    append_if_finite(out, v[0], v[1], v[2]);
  }
  return out;
}

LoadedCloud load_kitti_bin(const std::string& path, std::uintmax_t size) {
  if (size % 16 != 0) fail(path, "size is not a multiple of 16 bytes (float32 x y z intensity): truncated?");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  std::vector<float> buf(size / 4);
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(size));
  if (!in) fail(path, "read error");
  LoadedCloud out;
  out.points.reserve(buf.size() / 4);
  for (std::size_t i = 0; i + 3 < buf.size(); i += 4) append_if_finite(out, buf[i], buf[i + 1], buf[i + 2]);
  return out;
}

}  // namespace

LoadedCloud load_cloud(const std::string& path, std::size_t min_points) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a directory");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) fail(path, "cannot read file size");
  if (size == 0) fail(path, "empty file");
  const std::string ext = lower_extension(path);
  LoadedCloud out;
  if (ext == ".pcd" || ext == ".ply")
    out = load_with_pcl(path, ext);
  else if (ext == ".xyz" || ext == ".txt")
    out = load_xyz_text(path);
  else if (ext == ".bin")
    out = load_kitti_bin(path, size);
  else
    fail(path, "unknown extension '" + ext + "' (supported: .pcd .ply .xyz .txt .bin)");
  if (out.points.size() < min_points)
    fail(path, std::to_string(out.points.size()) + " finite points (" + std::to_string(out.dropped_nonfinite) +
                   " non-finite dropped), need at least " + std::to_string(min_points));
  return out;
}

void save_ply(const std::string& path, const Points& points) {
  std::ofstream os(path, std::ios::binary);
  if (!os) throw InputError("cannot write '" + path + "'");
  os << "ply\nformat binary_little_endian 1.0\nelement vertex " << points.size()
     << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : points) os.write(reinterpret_cast<const char*>(p.data()), 3 * sizeof(float));
  if (!os) throw InputError("failed writing '" + path + "'");
}

Eigen::Matrix4d load_matrix4(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError("cannot open matrix file '" + path + "'");
  std::vector<double> v;
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0')
      throw InputError("matrix file '" + path + "': '" + tok + "' is not a number");
    v.push_back(x);
  }
  if (v.size() != 16)
    throw InputError("matrix file '" + path + "': expected 16 numbers (4x4, row-major), found " +
                     std::to_string(v.size()));
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(v[4 * r + c])) throw InputError("matrix file '" + path + "': non-finite entry");
      T(r, c) = v[4 * r + c];
    }
  return T;
}

}  // namespace spherenet
