#include <spherenet/features/spheroid_generator.hpp>

#include <spherenet/features/lrf.hpp>
#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/util/random.hpp>

#include <omp.h>

namespace spherenet {

void compute_spheroids(const Points& cloud, const Points& keypoints, const SpheroidConfig& config,
                       std::uint64_t seed, std::vector<float>& grids, int num_threads) {
  VoxelConfig voxel = config.voxel;
  voxel.radius = config.radius;
  const SphericalVoxelizer voxelizer(voxel);
  const PatchExtractor extractor(cloud, PatchConfig{config.radius, config.points_per_patch});
  const std::size_t grid_size = static_cast<std::size_t>(voxel.grid_size());
  grids.assign(keypoints.size() * grid_size, 0.f);
  const int threads = num_threads > 0 ? num_threads : omp_get_max_threads();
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
      float* out = grids.data() + static_cast<std::size_t>(k) * grid_size;
      if (patch.sampled.empty()) continue;  // isolated keypoint: the grid stays zero
      const Eigen::Matrix3f R = rotation_to_positive_z(lrf_z_axis(cloud, patch.neighbours, kp, config.radius));
      local.clear();
      for (int idx : patch.sampled) local.push_back(R * (cloud[static_cast<std::size_t>(idx)] - kp));
      voxelizer.voxelize(local, out, scratch.data());
    }
  }
}

}  // namespace spherenet
