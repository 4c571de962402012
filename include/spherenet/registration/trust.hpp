// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The verdict and the refit that prepares it. The verdict is judged on the final transform at its own
// distance, independent of the estimators' inlier threshold: a loose threshold makes an estimator accept
// anything; it must not make the verdict do so.
#include <spherenet/registration/surface_evidence.hpp>
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

/// "trusted": converged with a confidence (confidence.hpp) of at least `min_confidence`, and evidence that meets
/// the model's minimums (ConfidenceModel::minimums). The evidence is counted at `inlier_distance`, independent
/// of the estimators' threshold.
struct TrustRule {
  float inlier_distance = 0.05f;  ///< m; R / 6
  /// < 0: the bundled confidence model's threshold (chosen for >= 99.5% precision, docs/results/confidence.md)
  double min_confidence = -1.0;
  int min_inliers = 30;  ///< the refit at the trust distance starts from at least this many matches
};

/// What the verdict was judged on.
struct TrustEvidence {
  int inliers = 0;            ///< correspondences within TrustRule::inlier_distance of the estimate
  double inlier_ratio = 0.0;  ///< inliers / all correspondences
  double spread = 0.0;        ///< smallest principal std (m) of those inliers' target keypoints
  /// smallest / largest principal std of those keypoints: near 0 when they lie on one plane or line (a wall,
  /// a floor), which fixes the motion only partly
  double flatness = 0.0;
  /// inliers of the best rival: a hypothesis of the estimator that is a different pose (more than 5 deg or two
  /// trust distances away), counted the same way. A close rival is a symmetric or repetitive scene.
  int rival_inliers = 0;
  /// the same over rivals that would be wrong if this pose is right (15 deg or R = 6 trust distances away): a
  /// near copy of the pose is no other answer
  int far_rival_inliers = 0;
  double free_space_share = -1.0;  ///< the verify stage's violating share of the pose; -1: not scored
  SurfaceEvidence surface;         ///< what the surfaces say (surface_evidence.hpp)
};

/// What the evidence is judged against besides the mutual matches: the estimator's other hypotheses
/// (PoseCandidate::T), the verify stage's free-space share of T and the surfaces' evidence for T.
struct EvidenceContext {
  std::vector<Eigen::Matrix4d> rivals;
  double free_space_share = -1.0;
  SurfaceEvidence surface;
};

/// The evidence for T over `correspondences` (the mutual matches) of the two keypoint sets.
TrustEvidence trust_evidence(const Points& source, const Points& target, const Correspondences& correspondences,
                             const Eigen::Matrix4d& T, float inlier_distance, const EvidenceContext& context = {});

/// Where the estimators' threshold is looser than the trust distance, the fit averages correspondences off by
/// up to the threshold and leaves near misses the rule would trust; T is refit by least squares on the
/// correspondences within the trust distance while their set grows (from at least max(3, rule.min_inliers)).
/// Returns whether T changed.
bool refit_at_trust_distance(const Points& source, const Points& target, const Correspondences& correspondences,
                             float threshold, const TrustRule& rule, Eigen::Matrix4d& T);

}  // namespace spherenet
