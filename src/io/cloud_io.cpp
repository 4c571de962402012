// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/io/cloud_io.hpp>

#include "field_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <utility>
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

// The values of one text line: separated by ',' / ';' if the line has one (CSV exports; spaces around values
// allowed), else by whitespace. x, y or z with a space inside (decimal commas: "1,5 2,5 3,5") is refused, not
// guessed; later columns may hold anything.
bool split_values(const std::string& line, std::vector<std::string>& out) {
  out.clear();
  constexpr const char* kSpace = " \t\r";
  if (line.find_first_of(",;") == std::string::npos) {
    std::istringstream words(line);
    for (std::string w; words >> w;) out.push_back(w);
    return true;
  }
  for (std::size_t begin = 0;;) {
    const std::size_t end = line.find_first_of(",;", begin);
    std::string value = line.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    const std::size_t first = value.find_first_not_of(kSpace);
    value =
        first == std::string::npos ? std::string() : value.substr(first, value.find_last_not_of(kSpace) - first + 1);
    if (out.size() < 3 && value.find_first_of(kSpace) != std::string::npos) return false;
    out.push_back(value);
    if (end == std::string::npos) return true;
    begin = end + 1;
  }
}

RawCloud load_xyz_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(path, "cannot open");
  io_detail::CloudBuilder cloud(0);
  std::vector<std::string> warnings;
  std::string line;
  std::vector<std::string> tok;
  std::size_t line_no = 0;
  bool first_values = true;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#' || line.compare(first, 2, "//") == 0) continue;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (!split_values(line, tok)) fail(path, where + "mixes spaces and ','/';' between values (decimal commas?)");
    if (tok.size() < 3) fail(path, where + "expected x y z");
    double v[3];
    bool numeric[3];
    for (int k = 0; k < 3; ++k)
      numeric[k] = io_detail::parse_number(tok[k].data(), tok[k].data() + tok[k].size(), v[k]);
    // A first line of names ("x y z", "X,Y,Z,R,G,B") is a column header, as spreadsheet exports write.
    if (first_values && !numeric[0] && !numeric[1] && !numeric[2]) {
      warnings.push_back(where + "taken as a column header");
      first_values = false;
      continue;
    }
    first_values = false;
    for (int k = 0; k < 3; ++k)
      if (!numeric[k]) fail(path, where + "'" + io_detail::printable(tok[k]) + "' is not a number");
    cloud.add(v[0], v[1], v[2]);
  }
  RawCloud out = cloud.finish();
  out.warnings.insert(out.warnings.begin(), warnings.begin(), warnings.end());
  return out;
}

RawCloud load_kitti_bin(const std::string& path, std::uintmax_t size) {
  if (size % 16 != 0) fail(path, "size is not a multiple of 16 bytes (float32 x y z intensity): truncated?");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  std::vector<float> buf(size / 4);
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(size));
  if (!in) fail(path, "read error");
  io_detail::CloudBuilder cloud(buf.size() / 4);
  for (std::size_t i = 0; i + 3 < buf.size(); i += 4) cloud.add(buf[i], buf[i + 1], buf[i + 2]);
  return cloud.finish();
}

std::string too_few_points(const RawCloud& cloud, std::size_t min_points) {
  return std::to_string(cloud.points.size()) + " finite points (" + std::to_string(cloud.dropped_nonfinite) +
         " non-finite dropped), need at least " + std::to_string(min_points);
}

// The size of a file that exists, is no folder and is not empty.
std::uintmax_t checked_size(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail(path, "no such file");
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a directory");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) fail(path, "cannot read file size");
  if (size == 0) fail(path, "empty file");
  return size;
}

}  // namespace

RawCloud read_cloud(const std::string& path, std::size_t min_points) {
  const auto size = checked_size(path);
  const std::string ext = lower_extension(path);
  RawCloud out;
  if (ext == ".pcd")
    out = io_detail::read_pcd(path, io_detail::read_file_bytes(path));
  else if (ext == ".ply")
    out = io_detail::read_ply(path, io_detail::read_file_bytes(path));
  else if (ext == ".xyz" || ext == ".txt" || ext == ".csv")
    out = load_xyz_text(path);
  else if (ext == ".las" || ext == ".laz")  // a .laz file fails with the reason (compressed points)
    out = io_detail::read_las(path, io_detail::read_file_bytes(path));
  else if (ext == ".bin")
    out = load_kitti_bin(path, size);
  else
    fail(path, "unknown extension '" + ext + "' (supported: .pcd .ply .las .xyz .txt .csv .bin)");
  if (out.points.size() < min_points) fail(path, too_few_points(out, min_points));
  return out;
}

RawCloud checked_cloud(PointsD points, const std::string& name, std::size_t min_points) {
  RawCloud out;
  const auto invalid = [](const Eigen::Vector3d& p) { return !io_detail::is_valid_point(p.x(), p.y(), p.z()); };
  const auto kept_end = std::remove_if(points.begin(), points.end(), invalid);
  out.dropped_nonfinite = static_cast<std::size_t>(points.end() - kept_end);
  points.erase(kept_end, points.end());
  out.points = std::move(points);
  if (out.points.size() < min_points) throw InputError(name + ": " + too_few_points(out, min_points));
  return out;
}

RawMesh read_mesh(const std::string& path) {
  checked_size(path);
  const std::string ext = lower_extension(path);
  if (ext != ".ply") fail(path, "unknown mesh extension '" + ext + "' (supported: .ply)");
  return io_detail::read_ply_mesh(path, io_detail::read_file_bytes(path));
}

Points to_float(const PointsD& points, const Eigen::Vector3d& offset) {
  Points out(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) out[i] = (points[i] - offset).cast<float>();
  return out;
}

LoadedCloud load_cloud(const std::string& path, std::size_t min_points) {
  // Clouds farther than this from the origin are moved near it before the conversion to float: at 4e6 m
  // (UTM northings) float32 resolves only 0.25-0.5 m, at 1e3 m still 0.06 mm.
  constexpr double kRecentreBeyond = 1e3;
  RawCloud raw = read_cloud(path, min_points);
  LoadedCloud out;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (const auto& p : raw.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!raw.points.empty() && std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()) > kRecentreBeyond)
    out.offset = (0.5 * (lo + hi)).array().round().matrix();  // whole metres: a readable offset
  out.points = to_float(raw.points, out.offset);
  out.dropped_nonfinite = raw.dropped_nonfinite;
  out.warnings = std::move(raw.warnings);
  return out;
}

void save_ply(const std::string& path, const Points& points, const Eigen::Vector3d& offset) {
  std::ofstream os(path, std::ios::binary);
  if (!os) throw InputError("cannot write '" + path + "'");
  const bool wide = !offset.isZero();
  const char* type = wide ? "double" : "float";
  os << "ply\nformat binary_little_endian 1.0\nelement vertex " << points.size() << "\nproperty " << type
     << " x\nproperty " << type << " y\nproperty " << type << " z\nend_header\n";
  for (const auto& p : points) {
    if (wide) {
      const Eigen::Vector3d q = offset + p.cast<double>();
      os.write(reinterpret_cast<const char*>(q.data()), 3 * sizeof(double));
    } else {
      os.write(reinterpret_cast<const char*>(p.data()), 3 * sizeof(float));
    }
  }
  os.close();  // a full disk shows on close (buffered data), not on write
  if (!os) throw InputError("failed writing '" + path + "' (disk full or I/O error)");
}

std::string rigid_transform_problem(const Eigen::Matrix4d& T) {
  if (!T.allFinite()) return "it has non-finite entries";
  if (T.row(3).cwiseAbs().head<3>().maxCoeff() > 1e-9 || std::abs(T(3, 3) - 1.0) > 1e-9)
    return "its last row is not 0 0 0 1 (transposed?)";
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double deviation = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  // 1e-3, not 1e-4: the official 3DMatch gt.log (redkitchen 6 59) deviates by 2.1e-4.
  if (deviation > 1e-3)
    return "its rotation block is not orthonormal (|R^T R - I| = " + std::to_string(deviation) + ")";
  if (R.determinant() < 0) return "its rotation block is a reflection (det < 0)";
  return "";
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
  const std::string problem = rigid_transform_problem(T);
  if (!problem.empty()) throw InputError("matrix file '" + path + "' is not a rigid transform: " + problem);
  return T;
}

}  // namespace spherenet
