// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// 3DMatch-noise (paper Sec. IV) and the rotated benchmark. Noise is applied to the WHOLE input cloud
// before anything else, seeded per fragment, so every method sees exactly the same noisy clouds.
//   type 1: per-coordinate Gaussian N(0, sigma^2) clipped to +-clip (default sigma = clip = 0.05 m;
//           in the intensity sweep the clip follows sigma, i.e. the sweep scales the whole distribution)
//   type 2: per-coordinate uniform U(-a, a), a = 0.05 m
//   type 3: a random `ratio` (default 5%) of the points is displaced by N(0, 0.5^2) per coordinate
//           (outliers; the point count stays the same)
//   type 4: Gaussian N(0, sigma^2), sigma = 0.05 m, along the viewing ray (p - origin)/|p - origin|
//           (depth noise). 3DMatch fragments are expressed in the frame of their first camera, so the
//           sensor position is the origin (0, 0, 0) of the fragment.
#include <spherenet/eval/metrics.hpp>
#include <spherenet/types.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace spherenet::eval {

/// The paper's noise types; the numbers are the paper's (Noise 1-4) and appear in tables and CSV files.
enum class NoiseType : int { None = 0, Gaussian = 1, Uniform = 2, Outliers = 3, Depth = 4 };

/// "none" or "0".."4" -> NoiseType; InputError otherwise.
NoiseType parse_noise_type(const std::string& text);
/// The paper's number of a type (0 = none).
inline int paper_number(NoiseType type) { return static_cast<int>(type); }

struct NoiseConfig {
  NoiseType type = NoiseType::None;
  double intensity = -1.0;     ///< sigma (1, 4), half-width (2), ratio (3); < 0: the paper's default
  double outlier_sigma = 0.5;  ///< type 3 displacement sigma (metres)
  /// The effective intensity (the default for the type when intensity < 0).
  double level() const;
  /// "none", "noise1(sigma=0.05)", ... for tables and cache keys.
  std::string label() const;
};

/// Returns a noisy copy of `cloud`; `seed` should already be mixed with the fragment id.
/// Throws InputError for an unknown type or a negative/invalid intensity.
Points apply_noise(const Points& cloud, const NoiseConfig& config, std::uint64_t seed,
                   const Eigen::Vector3d& origin = Eigen::Vector3d::Zero());

/// A uniform random rotation from `seed` (normalised Gaussian quaternion).
Eigen::Matrix3d random_rotation(std::uint64_t seed);

/// Applies R (about the origin) to every point.
Points rotate_points(const Points& cloud, const Eigen::Matrix3d& R);

/// GT of a pair after rotating the source cloud by R_source and the target by R_target (rotated benchmark):
/// T_gt' = R_t T_gt R_s^T. The official error of E' = R_s E R_s^T is xi' = D xi with D = diag(R_s, R_s), so
/// Info' = D Info D^T gives every estimate the same error as in the unrotated frames. Exact because the
/// translation block of a gt.info matrix is N * I, so the normaliser Info(0,0) = N is rotation invariant.
void rotate_gt(const Eigen::Matrix3d& R_source, const Eigen::Matrix3d& R_target, Eigen::Matrix4d& T_gt, Matrix6d& info);

}  // namespace spherenet::eval
