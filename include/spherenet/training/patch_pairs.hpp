// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Training data: matching patch pairs from overlapping fragments with a known pose, voxelised by the
// same spheroid generator that inference uses (one voxelizer, one truth).
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace spherenet {

/// Random corruption of each fragment before its patches are cut, so the network learns to ignore
/// sensor noise, outliers and density changes. Each fragment of a pair is augmented independently
/// with probability `probability`, by one of: Gaussian jitter, depth (along-ray) noise, outliers,
/// with a random voxel downsampling on top.
struct Augmentation {
  double probability = 0.0;          ///< 0 = off
  double gaussian_sigma_max = 0.03;  ///< metres, sigma ~ U(0.002, max), clipped at 1 sigma... as 3DMatch-noise 1
  double depth_sigma_max = 0.03;     ///< metres, along the ray from the fragment origin
  double outlier_ratio_max = 0.05;   ///< share of points displaced by N(0, outlier_sigma^2)
  double outlier_sigma = 0.5;        ///< metres
  float density_voxel_max = 0.03f;   ///< metres, voxel ~ U(0, max) (0: keep full density)
  double sigma_min = 0.002;          ///< metres, the smallest noise sigma drawn
  float density_voxel_min = 0.005f;  ///< metres, a smaller drawn voxel keeps full density
};

struct PatchPairConfig {
  SpheroidConfig spheroid;           ///< must match the model being trained
  int patches_per_pair = 128;        ///< anchors drawn per fragment pair (fewer if the overlap is small)
  float match_distance = 0.025f;     ///< an anchor needs a source point this close under the GT pose
  float min_anchor_spacing = 0.10f;  ///< anchors of one pair are at least this far apart, so that no
                                     ///< other anchor's positive is a true match (in-batch negatives)
  Augmentation augment;
};

/// Patch pairs of one fragment pair: grid k of `anchors` (from the target) and of `positives` (from
/// the source) show the same surface point. Layout per grid: spherical_voxelizer.hpp.
struct PatchPairs {
  int count = 0;
  int grid_size = 0;
  std::vector<float> anchors;    ///< count x grid_size
  std::vector<float> positives;  ///< count x grid_size
  Points anchor_points;          ///< keypoints in the target frame
};

/// Sets config.spheroid.radius = radius and every distance above (match distance, anchor spacing, the
/// augmentation's noise sigmas and density voxel) to its default's ratio of R = 0.30 m, the radius the
/// defaults are set for (registration/scale.hpp), so data at another scale is cut alike relative to R.
void scale_patch_distances(PatchPairConfig& config, float radius);

/// Draws anchors among target points that have a source point within match_distance under
/// T_target_source, takes that nearest source point as the positive keypoint, and cuts both patches
/// with independent random samples. Deterministic for a seed.
PatchPairs sample_patch_pairs(const Points& target, const Points& source, const Eigen::Matrix4d& T_target_source,
                              const PatchPairConfig& config, std::uint64_t seed, int num_threads = 0);

/// Applies `augment` to one fragment (a no-op when the draw says so); origin = sensor position.
Points augment_fragment(const Points& cloud, const Augmentation& augment, std::uint64_t seed);

}  // namespace spherenet
