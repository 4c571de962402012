// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The paper's "spheroid generator": patch -> point transform layer (LRF) -> spherical voxel grid, for
// many keypoints at once (OpenMP over keypoints). This is the one code path shared by inference and by
// training-data export, so the network always sees grids made the same way.
#include <spherenet/features/lrf.hpp>
#include <spherenet/features/spherical_voxelizer.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace spherenet {

/// How patches are found and voxelised. Both follow the same rules (every point within R feeds the LRF,
/// a uniform random sample of points_per_patch is voxelised, the keypoint's nearest point always in it),
/// so the network sees the same kind of grid; they differ in which random sample a seed picks and in
/// the last bits of the angles.
enum class FrontEnd {
  Reference,  ///< FLANN kd-tree radius search, mt19937_64 sampling, libm angles: the first release's grids
  Fast,       ///< cell-grid ball query (CellIndex), SplitMix64 sampling, polynomial angles
};

/// The front end registration and training export use unless told otherwise: Fast (as cheap as Reference on
/// a quiet machine, 2x cheaper on a loaded one, the same accuracy on 3dmatch-mini, the synthetic validation
/// set, streets and the bunny: docs/results/speed.md); Reference reproduces the grids of the first measurements.
constexpr FrontEnd kDefaultFrontEnd = FrontEnd::Fast;

struct SpheroidConfig {
  float radius = 0.30f;                   ///< patch radius R in metres; also the voxel grid radius
  int points_per_patch = 2048;            ///< fixed patch sample size (see PatchExtractor)
  VoxelConfig voxel;                      ///< bins and MSF; voxel.radius is replaced by `radius`
  FrontEnd front_end = kDefaultFrontEnd;  ///< a run-time choice, not a property of the model
};

struct Patch;
class SphericalVoxelizer;

/// One patch's point transform layer + voxelization: LRF from patch.neighbours, the sampled points
/// rotated into it, voted into `out` (voxelizer.config().grid_size() floats). `local` and `scratch`
/// are caller-owned buffers reused across patches. An empty sample leaves `out` untouched.
void voxelize_patch(const Points& cloud, const Patch& patch, const Point& keypoint, const SphericalVoxelizer& voxelizer,
                    Points& local, float* scratch, float* out, LrfSummation summation = LrfSummation::Sequential);

/// The spheroid generator over one cloud, whose search structure (kd-tree or cell index) is built once for
/// any number of calls. The cloud must outlive the generator.
class SpheroidGenerator {
 public:
  /// InputError for an empty cloud (or one the fast front end's cell index refuses).
  SpheroidGenerator(const Points& cloud, const SpheroidConfig& config, int num_threads = 0);
  ~SpheroidGenerator();
  SpheroidGenerator(const SpheroidGenerator&) = delete;
  SpheroidGenerator& operator=(const SpheroidGenerator&) = delete;

  std::size_t grid_size() const;  ///< floats per patch
  /// count x grid_size() floats into `grids`, as compute_spheroids() describes.
  void compute(const Point* keypoints, std::size_t count, std::uint64_t seed, std::uint64_t first_index,
               float* grids) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Fills `grids` with keypoints.size() x grid_size floats (layout in spherical_voxelizer.hpp). The
/// patch of keypoint k is sampled with seed mix_seed(seed, first_index + k), so output does not depend on
/// threads, and keypoints appended to a list later (first_index: how many came before) get the grids they
/// would have got in one call. num_threads <= 0 uses all OpenMP threads. A keypoint with no neighbour
/// yields an all-zero grid.
void compute_spheroids(const Points& cloud, const Points& keypoints, const SpheroidConfig& config, std::uint64_t seed,
                       std::vector<float>& grids, int num_threads = 0, std::uint64_t first_index = 0);

}  // namespace spherenet
