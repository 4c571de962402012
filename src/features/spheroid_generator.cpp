// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/util/threads.hpp>

#include <spherenet/features/lrf.hpp>
#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/util/random.hpp>

#include <omp.h>

namespace spherenet {

void voxelize_patch(const Points& cloud, const Patch& patch, const Point& keypoint, const SphericalVoxelizer& voxelizer,
                    Points& local, float* scratch, float* out) {
  if (patch.sampled.empty()) return;  // isolated keypoint: the grid stays as it is (zero)
  const float radius = voxelizer.config().radius;
  const Eigen::Matrix3f R = rotation_to_positive_z(lrf_z_axis(cloud, patch.neighbours, keypoint, radius));
  local.clear();
  for (int idx : patch.sampled) local.push_back(R * (cloud[static_cast<std::size_t>(idx)] - keypoint));
  voxelizer.voxelize(local, out, scratch);
}

void compute_spheroids(const Points& cloud, const Points& keypoints, const SpheroidConfig& config, std::uint64_t seed,
                       std::vector<float>& grids, int num_threads) {
  VoxelConfig voxel = config.voxel;
  voxel.radius = config.radius;
  const SphericalVoxelizer voxelizer(voxel);
  const PatchExtractor extractor(cloud, PatchConfig{config.radius, config.points_per_patch});
  const std::size_t grid_size = static_cast<std::size_t>(voxel.grid_size());
  grids.assign(keypoints.size() * grid_size, 0.f);
  const int threads = resolve_threads(num_threads);
  const long n = static_cast<long>(keypoints.size());

#pragma omp parallel num_threads(threads)
  {
    // Per-thread buffers, reused across patches: no allocation in the steady state.
    Patch patch;
    Points local;
    local.reserve(static_cast<std::size_t>(config.points_per_patch));
    std::vector<float> scratch(static_cast<std::size_t>(voxel.n_r * voxel.n_theta * voxel.n_phi));
#pragma omp for schedule(dynamic, 16)
    for (long k = 0; k < n; ++k) {
      const Point& kp = keypoints[static_cast<std::size_t>(k)];
      extractor.extract(kp, mix_seed(seed, static_cast<std::uint64_t>(k)), patch);
      voxelize_patch(cloud, patch, kp, voxelizer, local, scratch.data(),
                     grids.data() + static_cast<std::size_t>(k) * grid_size);
    }
  }
}

}  // namespace spherenet
