// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The verdict and the refit that prepares it. The verdict is judged on the final transform at its own
// distance, independent of the estimators' inlier threshold: a loose threshold makes an estimator accept
// anything; it must not make the verdict do so.
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

/// "trusted": converged, and among the correspondences within `inlier_distance` of the estimate at least
/// `min_inliers`, at least `min_inlier_ratio` of all correspondences, spread in all three directions (the
/// smallest principal standard deviation of their target keypoints at least `min_spread`: collinear or
/// coplanar inliers do not fix a rigid motion), and (opt-in) a free-space share of at most
/// `max_free_space_share`. Calibrated on held-out synthetic and negative pairs (docs/results/trust.md).
struct TrustRule {
  int min_inliers = 30;
  double min_inlier_ratio = 0.05;
  float inlier_distance = 0.05f;  ///< m; R / 6
  float min_spread = 0.1f;        ///< m; R / 3
  /// 1 = off. Right poses of noisy real fragments reach shares of 0.144 and wrong trusted ones 0.146, so
  /// the share does not separate them well enough to be on by default.
  double max_free_space_share = 1.0;
};

/// What the verdict was judged on.
struct TrustEvidence {
  int inliers = 0;            ///< correspondences within TrustRule::inlier_distance of the estimate
  double inlier_ratio = 0.0;  ///< inliers / all correspondences
  double spread = 0.0;        ///< smallest principal std (m) of those inliers' target keypoints
};

/// The evidence for T over `correspondences` of the two keypoint sets.
TrustEvidence trust_evidence(const Points& source, const Points& target, const Correspondences& correspondences,
                             const Eigen::Matrix4d& T, float inlier_distance);

/// The rule applied to the evidence; free_space_share < 0 means "not scored" (never fails the opt-in test).
bool is_trusted(const TrustEvidence& evidence, const TrustRule& rule, double free_space_share);

/// Where the estimators' threshold is looser than the trust distance, the fit averages correspondences off by
/// up to the threshold and leaves near misses the rule would trust; T is refit by least squares on the
/// correspondences within the trust distance while their set grows (from at least max(3, rule.min_inliers)).
/// Returns whether T changed.
bool refit_at_trust_distance(const Points& source, const Points& target, const Correspondences& correspondences,
                             float threshold, const TrustRule& rule, Eigen::Matrix4d& T);

}  // namespace spherenet
