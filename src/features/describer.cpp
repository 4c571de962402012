// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/describer.hpp>

#include <spherenet/features/scnn_model.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/threads.hpp>
#include <spherenet/util/timer.hpp>

#include <algorithm>
#include <memory>
#include <stdexcept>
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

// Each of `blocks` below `m`, in order (m may be empty: its width is taken from the blocks).
void append_rows(DescriptorMatrix& m, const std::vector<DescriptorMatrix>& blocks) {
  Eigen::Index total = m.rows(), cols = m.cols();
  for (const DescriptorMatrix& b : blocks) {
    total += b.rows();
    if (m.rows() == 0) cols = std::max(cols, b.cols());
  }
  if (total == m.rows()) {
    if (total == 0) m.resize(0, cols);  // no rows yet, but the width known
    return;
  }
  DescriptorMatrix out(total, cols);
  Eigen::Index at = m.rows();
  if (at > 0) out.topRows(at) = m;
  for (const DescriptorMatrix& b : blocks) {
    if (b.rows() == 0) continue;
    out.middleRows(at, b.rows()) = b;
    at += b.rows();
  }
  m = std::move(out);
}

// The spheroid generator kept between rounds, with the cloud it was built over.
struct ScnnPrepared final : PreparedCloud {
  ScnnPrepared(const Points& c, const SpheroidConfig& config, int threads) : cloud(&c), generator(c, config, threads) {}
  const Points* cloud;
  SpheroidGenerator generator;
};

}  // namespace

std::unique_ptr<PreparedCloud> Describer::prepare(const Points&) const { return nullptr; }

FpfhDescriber::FpfhDescriber(FpfhConfig config, int num_threads) : config_(config), threads_(num_threads) {}

SamplingCopy FpfhDescriber::sampling_copy(const Points& cloud) const {
  return voxel_copy(cloud, config_.voxel_size, config_.surface_min_points);
}

Points FpfhDescriber::surface_for_given_keypoints(const Points& cloud) const {
  return config_.voxel_size > 0.f ? voxel_downsample(cloud, config_.voxel_size) : Points();
}

void FpfhDescriber::compute(const Points&, const Points& surface, std::uint64_t, Features& f, std::size_t first,
                            const PreparedCloud*) const {
  Stopwatch watch;
  append_rows(f.descriptors, {compute_fpfh(surface, tail(f.keypoints, first), config_, threads_)});
  f.times.fpfh += watch.seconds();
}

ScnnDescriber::ScnnDescriber(std::shared_ptr<const ScnnModel> model, SpheroidConfig spheroid, KeypointSampling sampling,
                             int num_threads)
    : model_(std::move(model)), spheroid_(spheroid), sampling_(sampling), threads_(num_threads) {}

SamplingCopy ScnnDescriber::sampling_copy(const Points& cloud) const {
  return voxel_copy(cloud, sampling_.voxel_size, sampling_.min_points);
}

// Patches always come from the full cloud, whatever copy the keypoints were drawn from. They go through the
// network a chunk at a time, so that one buffer of a few MB holds the grids (hot in cache when the network
// reads them) rather than one for every keypoint (25 MB for 500, written once and read back from memory).
std::unique_ptr<PreparedCloud> ScnnDescriber::prepare(const Points& cloud) const {
  return std::make_unique<ScnnPrepared>(cloud, spheroid_, threads_);
}

void ScnnDescriber::compute(const Points& cloud, const Points&, std::uint64_t seed, Features& f, std::size_t first,
                            const PreparedCloud* prepared) const {
  Stopwatch watch;
  const auto* kept = dynamic_cast<const ScnnPrepared*>(prepared);
  if (prepared != nullptr && (kept == nullptr || kept->cloud != &cloud))
    throw std::invalid_argument("ScnnDescriber::compute: `prepared` is not this describer's prepare(cloud)");
  std::unique_ptr<ScnnPrepared> own;  // no prepared state given: this call's own
  if (kept == nullptr) {
    own = std::make_unique<ScnnPrepared>(cloud, spheroid_, threads_);
    kept = own.get();
  }
  const SpheroidGenerator& generator = kept->generator;
  f.times.spheroids += watch.seconds();
  const std::size_t chunk = 32 * static_cast<std::size_t>(resolve_threads(threads_));
  std::vector<float> grids;
  std::vector<DescriptorMatrix> rows{DescriptorMatrix(0, model_->info().descriptor_dim)};
  for (std::size_t at = first; at < f.keypoints.size(); at += chunk) {
    const std::size_t count = std::min(chunk, f.keypoints.size() - at);
    watch.reset();
    grids.resize(count * generator.grid_size());
    generator.compute(f.keypoints.data() + at, count, mix_seed(seed, kPatchStream), at, grids.data());
    f.times.spheroids += watch.seconds();
    watch.reset();
    rows.push_back(model_->describe(grids.data(), static_cast<int>(count)));
    f.times.network += watch.seconds();
  }
  append_rows(f.descriptors, rows);
}

}  // namespace spherenet
