// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/voxel_grid.hpp>

#include "points/radix_sort.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace spherenet {
namespace {

// The points in voxel order (voxel index x, then y, then z; within a voxel, point order) and each voxel's
// [begin, end) in that order. Sorting instead of hashing gives a deterministic output order without
// hash-map overhead.
struct VoxelOrder {
  std::vector<std::uint32_t> index;
  std::vector<std::pair<std::size_t, std::size_t>> runs;
};

struct VoxelIndex {
  std::int64_t x, y, z;
};

VoxelIndex voxel_of(const Point& p, float inv) {
  return {static_cast<std::int64_t>(std::floor(p.x() * inv)), static_cast<std::int64_t>(std::floor(p.y() * inv)),
          static_cast<std::int64_t>(std::floor(p.z() * inv))};
}

// The cell order's keys as the voxels' runs.
VoxelOrder runs_of(const std::vector<KeyedIndex>& sorted) {
  VoxelOrder order;
  order.index.resize(sorted.size());
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    order.index[i] = sorted[i].index;
    if (i == 0 || sorted[i].key != sorted[i - 1].key) order.runs.emplace_back(i, i);
    order.runs.back().second = i + 1;
  }
  return order;
}

// The voxel order by a comparison sort of the voxel indices, where they do not pack into one key.
VoxelOrder compared_order(const Points& points, float inv) {
  struct Keyed {
    VoxelIndex v;
    std::uint32_t point;
  };
  std::vector<Keyed> keyed(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) keyed[i] = {voxel_of(points[i], inv), static_cast<std::uint32_t>(i)};
  const auto same = [](const VoxelIndex& a, const VoxelIndex& b) { return a.x == b.x && a.y == b.y && a.z == b.z; };
  std::sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) {
    if (a.v.x != b.v.x) return a.v.x < b.v.x;
    if (a.v.y != b.v.y) return a.v.y < b.v.y;
    if (a.v.z != b.v.z) return a.v.z < b.v.z;
    return a.point < b.point;
  });
  VoxelOrder order;
  order.index.resize(keyed.size());
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    order.index[i] = keyed[i].point;
    if (i == 0 || !same(keyed[i].v, keyed[i - 1].v)) order.runs.emplace_back(i, i);
    order.runs.back().second = i + 1;
  }
  return order;
}

VoxelOrder voxel_order(const Points& points, float voxel_size) {
  // A voxel index must fit its integer: beyond 2^62 the float-to-int conversion is undefined behaviour
  // (a 1e-30 m voxel, or a 1e38 m coordinate). Such a grid means nothing anyway.
  float extent = 0.f;
  for (const auto& p : points) extent = std::max(extent, p.cwiseAbs().maxCoeff());
  if (!(static_cast<double>(extent) / voxel_size < 4.6e18))
    throw InputError("voxel size " + std::to_string(voxel_size) + " m is too small for coordinates up to " +
                     std::to_string(extent) + " m");
  const float inv = 1.f / voxel_size;
  // Where the voxel indices, less their minimums, pack into one key (any cloud short of 2^21 voxels a side),
  // by radix; it gives the comparison sort's order exactly. A voxel copy took about 7% of a 1000-keypoint
  // pair by the comparison sort.
  std::vector<KeyedIndex> sorted;
  if (cell_order(
          points.size(), [&](std::size_t i) { return voxel_of(points[i], inv); }, sorted))
    return runs_of(sorted);
  return compared_order(points, inv);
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

Points centroids(const Points& points, const VoxelOrder& order, std::size_t min_points) {
  Points out;
  out.reserve(order.runs.size());
  for (const auto& [b, e] : order.runs) {
    if (e - b < min_points) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t j = b; j < e; ++j) sum += points[order.index[j]].cast<double>();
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
  return centroids(points, voxel_order(points, voxel_size), 1);
}

SurfaceVoxels voxel_downsample_surface(const Points& points, float voxel_size, int min_points, bool keep_every_voxel) {
  check_voxel_size(voxel_size);
  if (min_points < 0) throw InputError("voxel_downsample_surface: min_points must be >= 0 (0: from the cloud)");
  SurfaceVoxels s;
  if (voxel_size <= 0.f || points.empty()) {
    s.points = points;
    return s;
  }
  const VoxelOrder order = voxel_order(points, voxel_size);
  s.typical_occupancy = typical_occupancy(order.runs, points.size());
  s.min_points = min_points > 0 ? min_points : stray_voxel_min_points(s.typical_occupancy);
  s.points = centroids(points, order, static_cast<std::size_t>(s.min_points));
  s.dropped_voxels = order.runs.size() - s.points.size();
  if (keep_every_voxel) s.every_voxel = s.min_points == 1 ? s.points : centroids(points, order, 1);
  return s;
}

}  // namespace spherenet
