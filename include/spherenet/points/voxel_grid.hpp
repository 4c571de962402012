// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

namespace spherenet {

/// Voxel-grid downsampling: one output point per occupied voxel, the centroid of its points.
/// The grid is anchored at the origin (voxel index = floor(p / voxel_size)), so two clouds in the same
/// frame share the grid. Output order is deterministic (sorted by voxel index). voxel_size <= 0 copies; InputError for
/// a non-finite voxel or one so small that voxel indices would overflow.
Points voxel_downsample(const Points& points, float voxel_size);

}  // namespace spherenet
