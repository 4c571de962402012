// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/util/threads.hpp>

#include <spherenet/features/lrf.hpp>
#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/points/cell_index.hpp>
#include <spherenet/util/random.hpp>

#include <omp.h>

namespace spherenet {

void voxelize_patch(const Points& cloud, const Patch& patch, const Point& keypoint, const SphericalVoxelizer& voxelizer,
                    Points& local, float* scratch, float* out, LrfSummation summation) {
  if (patch.sampled.empty()) return;  // isolated keypoint: the grid stays as it is (zero)
  const float radius = voxelizer.config().radius;
  const Eigen::Matrix3f R = rotation_to_positive_z(lrf_z_axis(cloud, patch.neighbours, keypoint, radius, summation));
  local.clear();
  for (int idx : patch.sampled) local.push_back(R * (cloud[static_cast<std::size_t>(idx)] - keypoint));
  voxelizer.voxelize(local, out, scratch);
}

namespace {

// Shared by both front ends: per-thread buffers reused across patches (no allocation in the steady
// state); `patch_of(k, patch)` fills keypoint k's patch with indices into `source`.
template <class PatchOf>
void spheroids_loop(const Points& source, const Points& keypoints, const SphericalVoxelizer& voxelizer,
                    LrfSummation summation, int threads, PatchOf&& patch_of, std::vector<float>& grids) {
  const VoxelConfig& voxel = voxelizer.config();
  const std::size_t grid_size = static_cast<std::size_t>(voxel.grid_size());
  grids.assign(keypoints.size() * grid_size, 0.f);
  const long n = static_cast<long>(keypoints.size());
#pragma omp parallel num_threads(threads)
  {
    Patch patch;
    Points local;
    std::vector<float> scratch(static_cast<std::size_t>(voxel.n_r * voxel.n_theta * voxel.n_phi));
#pragma omp for schedule(dynamic, 16)
    for (long k = 0; k < n; ++k) {
      patch_of(k, patch);
      voxelize_patch(source, patch, keypoints[static_cast<std::size_t>(k)], voxelizer, local, scratch.data(),
                     grids.data() + static_cast<std::size_t>(k) * grid_size, summation);
    }
  }
}

}  // namespace

void compute_spheroids(const Points& cloud, const Points& keypoints, const SpheroidConfig& config, std::uint64_t seed,
                       std::vector<float>& grids, int num_threads, std::uint64_t first_index) {
  VoxelConfig voxel = config.voxel;
  voxel.radius = config.radius;
  const int threads = resolve_threads(num_threads);
  if (config.front_end == FrontEnd::Reference) {
    const SphericalVoxelizer voxelizer(voxel);
    const PatchExtractor extractor(cloud, PatchConfig{config.radius, config.points_per_patch});
    spheroids_loop(
        cloud, keypoints, voxelizer, LrfSummation::Sequential, threads,
        [&](long k, Patch& patch) {
          extractor.extract(keypoints[static_cast<std::size_t>(k)],
                            mix_seed(seed, first_index + static_cast<std::uint64_t>(k)), patch);
        },
        grids);
    return;
  }
  // Fast: cells of edge R, so a ball query reads the 27 cells around the keypoint (a few contiguous
  // runs of the sorted copy), and the LRF and the sample read that copy too.
  if (cloud.empty()) throw InputError("compute_spheroids: empty cloud");
  const SphericalVoxelizer voxelizer(voxel, SphericalVoxelizer::Angles::Polynomial);
  const CellIndex index(cloud, config.radius);
  spheroids_loop(
      index.sorted(), keypoints, voxelizer, LrfSummation::Lanes, threads,
      [&](long k, Patch& patch) {
        index.ball(keypoints[static_cast<std::size_t>(k)], config.radius, patch.neighbours, patch.squared_distances);
        sample_patch_indices_fast(patch.neighbours, config.points_per_patch,
                                  nearest_neighbour(patch.neighbours, patch.squared_distances),
                                  mix_seed(seed, first_index + static_cast<std::uint64_t>(k)), patch.sampled);
      },
      grids);
}

}  // namespace spherenet
