// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/describer.hpp>

#include <spherenet/features/scnn_model.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include <algorithm>
#include <utility>
#include <vector>

namespace spherenet {
namespace {

// The patch sampler's random stream under a cloud's seed (the keypoints' is 1, drawn by the registrar).
constexpr std::uint64_t kPatchStream = 2;

// A voxel copy for keypoint sampling: every voxel for min_points 1 (the plain grid), else without the voxels
// of stray points; voxel <= 0: none (the cloud itself).
SamplingCopy voxel_copy(const Points& cloud, float voxel, int min_points) {
  if (voxel <= 0.f) return {};
  SurfaceVoxels s = voxel_downsample_surface(cloud, voxel, min_points, true);
  return {std::move(s.points), std::move(s.every_voxel), voxel};
}

Points tail(const Points& points, std::size_t first) {
  return Points(points.begin() + static_cast<std::ptrdiff_t>(std::min(first, points.size())), points.end());
}

// `rows` below `m` (m may be empty: its width is taken from `rows`).
void append_rows(DescriptorMatrix& m, const DescriptorMatrix& rows) {
  if (m.rows() == 0) {
    m = rows;
    return;
  }
  DescriptorMatrix out(m.rows() + rows.rows(), m.cols());
  out.topRows(m.rows()) = m;
  out.bottomRows(rows.rows()) = rows;
  m = std::move(out);
}

}  // namespace

FpfhDescriber::FpfhDescriber(FpfhConfig config, int num_threads) : config_(config), threads_(num_threads) {}

SamplingCopy FpfhDescriber::sampling_copy(const Points& cloud) const {
  return voxel_copy(cloud, config_.voxel_size, config_.surface_min_points);
}

Points FpfhDescriber::surface_for_given_keypoints(const Points& cloud) const {
  return config_.voxel_size > 0.f ? voxel_downsample(cloud, config_.voxel_size) : Points();
}

void FpfhDescriber::compute(const Points&, const Points& surface, std::uint64_t, Features& f, std::size_t first) const {
  Stopwatch watch;
  append_rows(f.descriptors, compute_fpfh(surface, tail(f.keypoints, first), config_, threads_));
  f.times.fpfh += watch.seconds();
}

ScnnDescriber::ScnnDescriber(std::shared_ptr<const ScnnModel> model, SpheroidConfig spheroid, KeypointSampling sampling,
                             int num_threads)
    : model_(std::move(model)), spheroid_(spheroid), sampling_(sampling), threads_(num_threads) {}

SamplingCopy ScnnDescriber::sampling_copy(const Points& cloud) const {
  return voxel_copy(cloud, sampling_.voxel_size, sampling_.min_points);
}

// Patches always come from the full cloud, whatever copy the keypoints were drawn from.
void ScnnDescriber::compute(const Points& cloud, const Points&, std::uint64_t seed, Features& f,
                            std::size_t first) const {
  Stopwatch watch;
  const Points keypoints = tail(f.keypoints, first);
  std::vector<float> grids;
  compute_spheroids(cloud, keypoints, spheroid_, mix_seed(seed, kPatchStream), grids, threads_, first);
  f.times.spheroids += watch.seconds();
  watch.reset();
  append_rows(f.descriptors, model_->describe(grids.data(), static_cast<int>(keypoints.size())));
  f.times.network += watch.seconds();
}

}  // namespace spherenet
