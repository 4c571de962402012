// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

#include <cstddef>

namespace spherenet {

/// Voxel-grid downsampling: one output point per occupied voxel, the centroid of its points.
/// The grid is anchored at the origin (voxel index = floor(p / voxel_size)), so two clouds in the same
/// frame share the grid. Output order is deterministic (sorted by voxel index). voxel_size <= 0 copies; InputError for
/// a non-finite voxel or one so small that voxel indices would overflow.
Points voxel_downsample(const Points& points, float voxel_size);

/// The most points a voxel may need to count as surface (see stray_voxel_min_points).
constexpr std::size_t kMaxStrayMinPoints = 3;

/// The fewest points a voxel must hold to count as surface when the cloud's typical voxel (the voxel of a random
/// point) holds `typical_occupancy`: half of it, at least 1 and at most kMaxStrayMinPoints. Why: an outlier
/// point is alone in its voxel almost always, but a surface voxel of a cloud denser than the grid holds many
/// points, so on such a cloud a voxel copy made of every occupied voxel is mostly outliers (5% displaced points
/// of a 250k-point 3DMatch fragment occupy ~70% of its 5 cm voxels); at most 3 keeps the sparse fringes of a
/// dense cloud (a far wall), and a cloud already at the grid's resolution (typical 1-3) keeps every voxel.
int stray_voxel_min_points(std::size_t typical_occupancy);

struct SurfaceVoxels {
  Points points;                      ///< centroids of the voxels holding at least min_points points
  std::size_t typical_occupancy = 0;  ///< points in the voxel of a random point (median over points)
  int min_points = 1;                 ///< the threshold used
  std::size_t dropped_voxels = 0;     ///< occupied voxels with fewer points
  Points every_voxel;  ///< with keep_every_voxel: every occupied voxel's centroid (voxel_downsample's output)
};

/// voxel_downsample without the voxels of stray points: voxels holding fewer than min_points points are dropped
/// (min_points 0: stray_voxel_min_points of the cloud's typical occupancy; 1: every voxel, voxel_downsample's
/// output). The keypoint sampling cloud of the SCNN descriptor. keep_every_voxel: also every_voxel, from the
/// same sort of the cloud.
SurfaceVoxels voxel_downsample_surface(const Points& points, float voxel_size, int min_points = 0,
                                       bool keep_every_voxel = false);

}  // namespace spherenet
