// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/training/patch_pairs.hpp>

#include <spherenet/eval/noise.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/scale.hpp>
#include <spherenet/util/random.hpp>

#include <flann/flann.hpp>

#include <numeric>

namespace spherenet {

Points augment_fragment(const Points& cloud, const Augmentation& augment, std::uint64_t seed) {
  Rng rng(seed);
  if (augment.probability <= 0.0 || rng.uniform() >= augment.probability) return cloud;
  eval::NoiseConfig noise;
  const double kind = rng.uniform();
  if (kind < 0.4) {
    noise.type = eval::NoiseType::Gaussian;
    noise.intensity = augment.sigma_min + rng.uniform() * std::max(0.0, augment.gaussian_sigma_max - augment.sigma_min);
  } else if (kind < 0.7) {
    noise.type = eval::NoiseType::Depth;
    noise.intensity = augment.sigma_min + rng.uniform() * std::max(0.0, augment.depth_sigma_max - augment.sigma_min);
  } else {
    noise.type = eval::NoiseType::Outliers;
    noise.intensity = rng.uniform() * augment.outlier_ratio_max;
    noise.outlier_sigma = augment.outlier_sigma;
  }
  Points out = noise.intensity > 0.0 ? eval::apply_noise(cloud, noise, rng.next()) : cloud;
  const float voxel = static_cast<float>(rng.uniform()) * augment.density_voxel_max;
  if (voxel > augment.density_voxel_min) out = voxel_downsample(out, voxel);
  return out;
}

void scale_patch_distances(PatchPairConfig& config, float radius) {
  const PatchPairConfig defaults;
  const float k = radius / kReferenceRadius;
  config.spheroid.radius = radius;
  config.match_distance = defaults.match_distance * k;
  config.min_anchor_spacing = defaults.min_anchor_spacing * k;
  config.augment.gaussian_sigma_max = defaults.augment.gaussian_sigma_max * k;
  config.augment.depth_sigma_max = defaults.augment.depth_sigma_max * k;
  config.augment.density_voxel_max = defaults.augment.density_voxel_max * k;
  config.augment.sigma_min = defaults.augment.sigma_min * k;
  config.augment.outlier_sigma = defaults.augment.outlier_sigma * k;
  config.augment.density_voxel_min = defaults.augment.density_voxel_min * k;
}

PatchPairs sample_patch_pairs(const Points& target, const Points& source, const Eigen::Matrix4d& T_target_source,
                              const PatchPairConfig& config, std::uint64_t seed, int num_threads) {
  PatchPairs out;
  VoxelConfig voxel = config.spheroid.voxel;
  voxel.radius = config.spheroid.radius;
  out.grid_size = voxel.grid_size();
  if (target.empty() || source.empty() || config.patches_per_pair <= 0) return out;

  // Source in the target frame, indexed for nearest-neighbour queries.
  const Eigen::Matrix3f R = T_target_source.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T_target_source.topRightCorner<3, 1>().cast<float>();
  Points moved;
  moved.reserve(source.size());
  for (const auto& p : source) moved.push_back(R * p + t);
  flann::KDTreeSingleIndex<flann::L2_Simple<float>> index(flann::Matrix<float>(moved.front().data(), moved.size(), 3),
                                                          flann::KDTreeSingleIndexParams(15));
  index.buildIndex();

  // Visit target points in random order; keep those in the overlap and far enough from earlier anchors.
  std::vector<int> shuffled(target.size());
  std::iota(shuffled.begin(), shuffled.end(), 0);
  Rng rng(mix_seed(seed, 1));
  for (std::size_t i = shuffled.size(); i > 1; --i) std::swap(shuffled[i - 1], shuffled[rng.next() % i]);
  Points anchors, positives;
  const float spacing2 = config.min_anchor_spacing * config.min_anchor_spacing;
  const float match2 = config.match_distance * config.match_distance;
  for (int idx : shuffled) {
    if (static_cast<int>(anchors.size()) >= config.patches_per_pair) break;
    const Point& a = target[static_cast<std::size_t>(idx)];
    bool crowded = false;
    for (const auto& b : anchors) crowded = crowded || (a - b).squaredNorm() < spacing2;
    if (crowded) continue;
    int nn = -1;
    float d2 = 0.f;
    flann::Matrix<float> q(const_cast<float*>(a.data()), 1, 3);
    flann::Matrix<int> nn_m(&nn, 1, 1);
    flann::Matrix<float> d2_m(&d2, 1, 1);
    index.knnSearch(q, nn_m, d2_m, 1, flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED));
    if (nn < 0 || d2 > match2) continue;
    anchors.push_back(a);
    positives.push_back(source[static_cast<std::size_t>(nn)]);
  }
  out.count = static_cast<int>(anchors.size());
  out.anchor_points = anchors;
  // Independent patch samples on each side: the two grids never share the exact points.
  compute_spheroids(target, anchors, config.spheroid, mix_seed(seed, 2), out.anchors, num_threads);
  compute_spheroids(source, positives, config.spheroid, mix_seed(seed, 3), out.positives, num_threads);
  return out;
}

}  // namespace spherenet
