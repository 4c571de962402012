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

// Bits needed for the values 0..range.
int bit_width(std::uint64_t range) {
  int bits = 0;
  while (bits < 64 && (range >> bits) != 0) ++bits;
  return bits;
}

// Sorts keyed (in point order) by (ix, iy, iz, index) in a few linear passes, where the voxel indices, less
// their minimums, pack into one 64-bit key (any cloud short of 2^21 voxels a side): a stable LSD radix sort of
// the packed keys keeps equal voxels in point order, so the result is the comparison sort's exactly. It sorts
// each cloud twice per pair (keypoint copy, evidence surface); the comparison sort took about 7% of a
// 1000-keypoint pair. False (nothing done) where the keys do not pack.
bool radix_sort(std::vector<Keyed>& keyed) {
  if (keyed.size() < 2) return true;
  Keyed lo = keyed.front(), hi = keyed.front();
  for (const Keyed& k : keyed) {
    lo = {std::min(lo.ix, k.ix), std::min(lo.iy, k.iy), std::min(lo.iz, k.iz), 0};
    hi = {std::max(hi.ix, k.ix), std::max(hi.iy, k.iy), std::max(hi.iz, k.iz), 0};
  }
  const auto range = [](std::int64_t a, std::int64_t b) {
    return static_cast<std::uint64_t>(b) - static_cast<std::uint64_t>(a);
  };
  const int bx = bit_width(range(lo.ix, hi.ix)), by = bit_width(range(lo.iy, hi.iy)),
            bz = bit_width(range(lo.iz, hi.iz));
  if (bx + by + bz > 64) return false;
  struct Packed {
    std::uint64_t key;
    std::uint32_t position;  // in keyed
  };
  std::vector<Packed> a(keyed.size()), b(keyed.size());
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    const Keyed& k = keyed[i];
    const std::uint64_t x = range(lo.ix, k.ix), y = range(lo.iy, k.iy), z = range(lo.iz, k.iz);
    a[i] = {(bx ? x << (by + bz) : 0) | (by ? y << bz : 0) | z, static_cast<std::uint32_t>(i)};
  }
  constexpr int kDigitBits = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kDigitBits;
  for (int shift = 0; shift < bx + by + bz; shift += kDigitBits) {
    std::vector<std::size_t> start(kBuckets + 1, 0);
    for (const Packed& p : a) ++start[((p.key >> shift) & (kBuckets - 1)) + 1];
    for (std::size_t d = 0; d < kBuckets; ++d) start[d + 1] += start[d];
    for (const Packed& p : a) b[start[(p.key >> shift) & (kBuckets - 1)]++] = p;
    a.swap(b);
  }
  std::vector<Keyed> sorted(keyed.size());
  for (std::size_t i = 0; i < a.size(); ++i) sorted[i] = keyed[a[i].position];
  keyed.swap(sorted);
  return true;
}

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
  if (!radix_sort(keyed))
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
