// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/voxel_grid.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace spherenet {

Points voxel_downsample(const Points& points, float voxel_size) {
  if (!std::isfinite(voxel_size)) throw InputError("voxel size must be finite");
  if (voxel_size <= 0.f || points.empty()) return points;
  // A voxel index must fit its integer: beyond 2^62 the float-to-int conversion is undefined behaviour
  // (a 1e-30 m voxel, or a 1e38 m coordinate). Such a grid means nothing anyway.
  float extent = 0.f;
  for (const auto& p : points) extent = std::max(extent, p.cwiseAbs().maxCoeff());
  if (!(static_cast<double>(extent) / voxel_size < 4.6e18))
    throw InputError("voxel size " + std::to_string(voxel_size) + " m is too small for coordinates up to " +
                     std::to_string(extent) + " m");
  // Sort points by voxel key instead of hashing: deterministic output order, no hash-map overhead.
  struct Keyed {
    std::int64_t ix, iy, iz;
    std::uint32_t index;
  };
  std::vector<Keyed> keyed(points.size());
  const float inv = 1.f / voxel_size;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    keyed[i] = {static_cast<std::int64_t>(std::floor(p.x() * inv)), static_cast<std::int64_t>(std::floor(p.y() * inv)),
                static_cast<std::int64_t>(std::floor(p.z() * inv)), static_cast<std::uint32_t>(i)};
  }
  std::sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) {
    if (a.ix != b.ix) return a.ix < b.ix;
    if (a.iy != b.iy) return a.iy < b.iy;
    if (a.iz != b.iz) return a.iz < b.iz;
    return a.index < b.index;
  });
  Points out;
  for (std::size_t i = 0; i < keyed.size();) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t j = i;
    while (j < keyed.size() && keyed[j].ix == keyed[i].ix && keyed[j].iy == keyed[i].iy && keyed[j].iz == keyed[i].iz) {
      sum += points[keyed[j].index].cast<double>();
      ++j;
    }
    out.push_back((sum / static_cast<double>(j - i)).cast<float>());
    i = j;
  }
  return out;
}

}  // namespace spherenet
