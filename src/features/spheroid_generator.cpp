// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/util/threads.hpp>

#include <spherenet/features/lrf.hpp>
#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/points/cell_index.hpp>
#include <spherenet/util/random.hpp>

#include <omp.h>

#include <algorithm>
#include <memory>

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

// Per-thread buffers reused across patches (no allocation in the steady state); `patch_of(k, patch)` fills
// keypoint k's patch with indices into `source`. A keypoint without neighbours gets an all-zero grid.
template <class PatchOf>
void spheroids_loop(const Points& source, const Point* keypoints, std::size_t count,
                    const SphericalVoxelizer& voxelizer, LrfSummation summation, int threads, PatchOf&& patch_of,
                    float* grids) {
  const VoxelConfig& voxel = voxelizer.config();
  const std::size_t grid_size = static_cast<std::size_t>(voxel.grid_size());
  const long n = static_cast<long>(count);
#pragma omp parallel num_threads(threads)
  {
    Patch patch;
    Points local;
    std::vector<float> scratch(static_cast<std::size_t>(voxel.n_r * voxel.n_theta * voxel.n_phi));
#pragma omp for schedule(dynamic, 1)
    for (long k = 0; k < n; ++k) {
      float* out = grids + static_cast<std::size_t>(k) * grid_size;
      patch_of(k, patch);
      if (patch.sampled.empty()) std::fill(out, out + grid_size, 0.f);
      voxelize_patch(source, patch, keypoints[k], voxelizer, local, scratch.data(), out, summation);
    }
  }
}

VoxelConfig voxels_of(const SpheroidConfig& config) {
  VoxelConfig voxel = config.voxel;
  voxel.radius = config.radius;
  return voxel;
}

}  // namespace

// Reference: FLANN's kd-tree over the cloud. Fast: cells of edge R, so a ball query reads the 27 cells
// around the keypoint (a few contiguous runs of the sorted copy), and the LRF and the sample read that copy.
struct SpheroidGenerator::Impl {
  Impl(const Points& cloud, const SpheroidConfig& c, int num_threads)
      : config(c),
        threads(resolve_threads(num_threads)),
        voxelizer(voxels_of(c), c.front_end == FrontEnd::Fast ? SphericalVoxelizer::Angles::Polynomial
                                                              : SphericalVoxelizer::Angles::Libm),
        source(cloud) {
    if (cloud.empty()) throw InputError("spheroid generator: empty cloud");
    if (c.front_end == FrontEnd::Reference)
      extractor = std::make_unique<PatchExtractor>(cloud, PatchConfig{c.radius, c.points_per_patch});
    else
      index = std::make_unique<CellIndex>(cloud, c.radius);
  }
  SpheroidConfig config;
  int threads;
  SphericalVoxelizer voxelizer;
  const Points& source;
  std::unique_ptr<PatchExtractor> extractor;
  std::unique_ptr<CellIndex> index;
};

SpheroidGenerator::SpheroidGenerator(const Points& cloud, const SpheroidConfig& config, int num_threads)
    : impl_(std::make_unique<Impl>(cloud, config, num_threads)) {}

SpheroidGenerator::~SpheroidGenerator() = default;

std::size_t SpheroidGenerator::grid_size() const {
  return static_cast<std::size_t>(impl_->voxelizer.config().grid_size());
}

void SpheroidGenerator::compute(const Point* keypoints, std::size_t count, std::uint64_t seed,
                                std::uint64_t first_index, float* grids) const {
  const Impl& m = *impl_;
  const auto patch_seed = [&](long k) { return mix_seed(seed, first_index + static_cast<std::uint64_t>(k)); };
  if (m.extractor) {
    spheroids_loop(
        m.source, keypoints, count, m.voxelizer, LrfSummation::Sequential, m.threads,
        [&](long k, Patch& patch) { m.extractor->extract(keypoints[k], patch_seed(k), patch); }, grids);
    return;
  }
  const float radius = m.config.radius;
  const int sample = m.config.points_per_patch;
  spheroids_loop(
      m.index->sorted(), keypoints, count, m.voxelizer, LrfSummation::Lanes, m.threads,
      [&](long k, Patch& patch) {
        m.index->ball(keypoints[k], radius, patch.neighbours, patch.squared_distances);
        sample_patch_indices_fast(patch.neighbours, sample,
                                  nearest_neighbour(patch.neighbours, patch.squared_distances), patch_seed(k),
                                  patch.sampled);
      },
      grids);
}

void compute_spheroids(const Points& cloud, const Points& keypoints, const SpheroidConfig& config, std::uint64_t seed,
                       std::vector<float>& grids, int num_threads, std::uint64_t first_index) {
  const SpheroidGenerator generator(cloud, config, num_threads);
  grids.resize(keypoints.size() * generator.grid_size());
  generator.compute(keypoints.data(), keypoints.size(), seed, first_index, grids.data());
}

}  // namespace spherenet
