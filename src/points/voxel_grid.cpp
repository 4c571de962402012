// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/voxel_grid.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace spherenet {
namespace {

struct Keyed {
  std::int64_t ix, iy, iz;
  std::uint32_t index;
  bool same_voxel(const Keyed& o) const { return ix == o.ix && iy == o.iy && iz == o.iz; }
};

// The points keyed by voxel index and sorted by it (then by point index): sorting instead of hashing gives a
// deterministic output order without hash-map overhead.
std::vector<Keyed> sorted_by_voxel(const Points& points, float voxel_size) {
  // A voxel index must fit its integer: beyond 2^62 the float-to-int conversion is undefined behaviour
  // (a 1e-30 m voxel, or a 1e38 m coordinate). Such a grid means nothing anyway.
  float extent = 0.f;
  for (const auto& p : points) extent = std::max(extent, p.cwiseAbs().maxCoeff());
  if (!(static_cast<double>(extent) / voxel_size < 4.6e18))
    throw InputError("voxel size " + std::to_string(voxel_size) + " m is too small for coordinates up to " +
                     std::to_string(extent) + " m");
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
  return keyed;
}

// [begin, end) of each voxel's run in the sorted list.
std::vector<std::pair<std::size_t, std::size_t>> voxel_runs(const std::vector<Keyed>& keyed) {
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  for (std::size_t i = 0; i < keyed.size();) {
    std::size_t j = i + 1;
    while (j < keyed.size() && keyed[j].same_voxel(keyed[i])) ++j;
    runs.emplace_back(i, j);
    i = j;
  }
  return runs;
}

// The number of points in the voxel of a random point (the median over points, not over voxels: stray points
// make many one-point voxels, and they must not set what a surface voxel holds).
std::size_t typical_occupancy(const std::vector<std::pair<std::size_t, std::size_t>>& runs, std::size_t num_points) {
  std::vector<std::size_t> sizes;
  sizes.reserve(runs.size());
  for (const auto& [b, e] : runs) sizes.push_back(e - b);
  std::sort(sizes.begin(), sizes.end());
  std::size_t seen = 0;
  for (const std::size_t s : sizes) {
    seen += s;
    if (2 * seen >= num_points) return s;
  }
  return sizes.empty() ? 0 : sizes.back();
}

Points centroids(const Points& points, const std::vector<Keyed>& keyed,
                 const std::vector<std::pair<std::size_t, std::size_t>>& runs, std::size_t min_points) {
  Points out;
  out.reserve(runs.size());
  for (const auto& [b, e] : runs) {
    if (e - b < min_points) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t j = b; j < e; ++j) sum += points[keyed[j].index].cast<double>();
    out.push_back((sum / static_cast<double>(e - b)).cast<float>());
  }
  return out;
}

void check_voxel_size(float voxel_size) {
  if (!std::isfinite(voxel_size)) throw InputError("voxel size must be finite");
}

}  // namespace

int stray_voxel_min_points(std::size_t typical_occupancy) {
  return static_cast<int>(std::clamp<std::size_t>(typical_occupancy / 2, 1, kMaxStrayMinPoints));
}

Points voxel_downsample(const Points& points, float voxel_size) {
  check_voxel_size(voxel_size);
  if (voxel_size <= 0.f || points.empty()) return points;
  const std::vector<Keyed> keyed = sorted_by_voxel(points, voxel_size);
  return centroids(points, keyed, voxel_runs(keyed), 1);
}

SurfaceVoxels voxel_downsample_surface(const Points& points, float voxel_size, int min_points) {
  check_voxel_size(voxel_size);
  if (min_points < 0) throw InputError("voxel_downsample_surface: min_points must be >= 0 (0: from the cloud)");
  SurfaceVoxels s;
  if (voxel_size <= 0.f || points.empty()) {
    s.points = points;
    return s;
  }
  const std::vector<Keyed> keyed = sorted_by_voxel(points, voxel_size);
  const auto runs = voxel_runs(keyed);
  s.typical_occupancy = typical_occupancy(runs, points.size());
  s.min_points = min_points > 0 ? min_points : stray_voxel_min_points(s.typical_occupancy);
  s.points = centroids(points, keyed, runs, static_cast<std::size_t>(s.min_points));
  s.dropped_voxels = runs.size() - s.points.size();
  return s;
}

}  // namespace spherenet
