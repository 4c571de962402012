// SPDX-License-Identifier: BSD-3-Clause
#include "field_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <utility>

namespace spherenet::io_detail {
namespace {

// Coordinates beyond this are no measurement (the Earth is 1.3e7 m across): counted as dropped, like NaN,
// so that one stray 1e38 cannot wreck the offset or overflow a voxel key later.
constexpr double kMaxCoordinate = 1e9;

}  // namespace

std::string read_file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot load '" + path + "': cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!in) throw InputError("cannot load '" + path + "': read error");
  return bytes;
}

bool is_valid_point(double x, double y, double z) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && std::abs(x) <= kMaxCoordinate &&
         std::abs(y) <= kMaxCoordinate && std::abs(z) <= kMaxCoordinate;
}

void CloudBuilder::add(double x, double y, double z) {
  if (is_valid_point(x, y, z))
    cloud_.points.emplace_back(x, y, z);
  else
    ++cloud_.dropped_nonfinite;
}

RawCloud CloudBuilder::finish() { return std::move(cloud_); }

bool parse_number(const char* begin, const char* end, double& out) {
  if (begin == end || end - begin > 64) return false;
  char buf[65];
  std::copy(begin, end, buf);
  buf[end - begin] = '\0';
  char* stop = nullptr;
  out = std::strtod(buf, &stop);
  return stop == buf + (end - begin);
}

}  // namespace spherenet::io_detail
