// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

namespace spherenet {

/// FPFH (PCL FPFHEstimationOMP, normals by NormalEstimationOMP), the classic baseline.
/// Defaults are the best classic setting measured on real 3DMatch pairs: the surface is the cloud
/// downsampled at 5 cm, normal radius 2x and feature radius 5x that voxel.
struct FpfhConfig {
  float voxel_size = 0.05f;  ///< the search surface is downsampled to this (<= 0: use the cloud as is)
  /// a voxel of that surface needs this many points: 1 (default) every voxel, the classic baseline; 0 the SCNN
  /// keypoint copy's rule (stray_voxel_min_points in voxel_grid.hpp: voxels of stray points are left out)
  int surface_min_points = 1;
  float normal_radius_factor = 2.f;
  float feature_radius_factor = 5.f;
  float normal_radius() const { return normal_radius_factor * voxel_size; }
  float feature_radius() const { return feature_radius_factor * voxel_size; }
};

/// 33-d FPFH at each keypoint over `surface` (already downsampled by the caller). Normals are flipped
/// towards the origin, PCL's default viewpoint, which is the sensor for fragments stored in their
/// first camera's frame. Rows are PCL's raw histograms (each of the 3 sub-histograms sums to 100), the
/// classic baseline as everyone runs it. A keypoint whose feature is undefined gets a zero row.
DescriptorMatrix compute_fpfh(const Points& surface, const Points& keypoints, const FpfhConfig& config,
                              int num_threads = 0);

}  // namespace spherenet
