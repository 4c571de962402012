// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Fragments as in 3DMatch: K consecutive depth frames fused into one cloud expressed in the frame of the
// fragment's first camera. Fusion is voxel averaging: each voxel outputs the weighted mean of the points that
// fell into it, with inverse-variance weights 1 / sigma_z(z)^2 so near, precise views dominate far, noisy ones.
#include <spherenet/synth/sensor.hpp>
#include <spherenet/types.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace spherenet::synth {

struct FusionConfig {
  int frames_per_fragment = 50;  ///< K consecutive frames per fragment (3DMatch: 50)
  int frame_step = 1;            ///< fuse every n-th of those K frames (1 = all; > 1 trades noise averaging for speed)
  double voxel = 0.01;           ///< m, output density (3DMatch TSDF: ~6 mm; its 2.5 cm copies: ~15-20k points)
  int min_observations = 1;      ///< voxels seen fewer times are dropped (suppresses isolated noise)
  void validate() const;         ///< throws InputError
};

/// Weighted voxel-average accumulator (private hash map inside; deterministic for a given insertion order).
class VoxelFusion {
 public:
  explicit VoxelFusion(double voxel);
  ~VoxelFusion();
  VoxelFusion(const VoxelFusion&) = delete;
  VoxelFusion& operator=(const VoxelFusion&) = delete;
  /// Adds points already in the output frame; weights may be empty (all 1).
  void add(const Points& points, const std::vector<float>& weights);
  /// Voxel means with at least `min_observations` points, sorted by voxel coordinate.
  Points extract(int min_observations = 1) const;
  std::size_t voxels() const;

 private:
  struct Impl;
  Impl* impl_;
  double voxel_;
};

/// Renders frames [first, first + K) of `poses` (camera -> world) and fuses them in the frame of poses[first].
/// Frame f's noise is seeded with mix_seed(seed, f), so the result is independent of how fragments are scheduled.
Points fuse_fragment(const Geometry& scene,
                     const std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>& poses,
                     int first, const CameraIntrinsics& K, const DepthSensorConfig& sensor, const FusionConfig& fusion,
                     std::uint64_t seed);

}  // namespace spherenet::synth
