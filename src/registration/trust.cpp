// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/trust.hpp>

#include <spherenet/points/local_normal.hpp>
#include <spherenet/registration/pose_verifier.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace spherenet {
namespace {

// Least-squares rounds of the refit at the trust distance (it stops as soon as its inlier set stops growing).
constexpr int kRefitRounds = 10;

// Target keypoints of the correspondences that T maps within `distance`.
std::vector<Eigen::Vector3d> inlier_targets(const Points& source, const Points& target,
                                            const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                            float distance) {
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  const float d2 = distance * distance;
  std::vector<Eigen::Vector3d> inliers;
  for (const Correspondence& c : correspondences) {
    const Point& s = source[static_cast<std::size_t>(c.source)];
    const Point& q = target[static_cast<std::size_t>(c.target)];
    if ((R * s + t - q).squaredNorm() <= d2) inliers.push_back(q.cast<double>());
  }
  return inliers;
}

// A rival is another pose as the hypothesis pools tell poses apart (5 deg, 0.10 m = 2 trust distances at R = 0.3 m).
constexpr double kRivalRotationDeg = 5.0;
constexpr double kRivalTrustDistances = 2.0;
// A far rival is beyond the tolerance of a right result (15 deg, R = 6 trust distances).
constexpr double kFarRivalRotationDeg = 15.0;
constexpr double kFarRivalTrustDistances = 6.0;

}  // namespace

TrustEvidence trust_evidence(const Points& source, const Points& target, const Correspondences& correspondences,
                             const Eigen::Matrix4d& T, float inlier_distance, const EvidenceContext& context) {
  const std::vector<Eigen::Vector3d> inliers = inlier_targets(source, target, correspondences, T, inlier_distance);
  TrustEvidence e;
  e.inliers = static_cast<int>(inliers.size());
  e.inlier_ratio = correspondences.empty() ? 0.0 : static_cast<double>(e.inliers) / correspondences.size();
  const Eigen::Vector3d stds = principal_stds(inliers);
  e.spread = stds(0);
  e.flatness = stds(2) > 0.0 ? stds(0) / stds(2) : 0.0;
  for (const Eigen::Matrix4d& rival : context.rivals) {
    if (same_pose(rival, T, kRivalRotationDeg, kRivalTrustDistances * inlier_distance)) continue;
    const int n = static_cast<int>(inlier_targets(source, target, correspondences, rival, inlier_distance).size());
    e.rival_inliers = std::max(e.rival_inliers, n);
    if (!same_pose(rival, T, kFarRivalRotationDeg, kFarRivalTrustDistances * inlier_distance))
      e.far_rival_inliers = std::max(e.far_rival_inliers, n);
  }
  e.free_space_share = context.free_space_share;
  e.surface = context.surface;
  return e;
}

bool refit_at_trust_distance(const Points& source, const Points& target, const Correspondences& correspondences,
                             float threshold, const TrustRule& rule, Eigen::Matrix4d& T) {
  const float tight = rule.inlier_distance;
  if (!(tight < threshold)) return false;
  if (correspondence_inliers(source, target, correspondences, T, tight).size() <
      static_cast<std::size_t>(std::max(3, rule.min_inliers)))
    return false;
  Eigen::Matrix4d refit = T;
  refine_on_inliers(source, target, correspondences, tight, kRefitRounds, refit);
  if (refit == T) return false;
  T = refit;
  return true;
}

}  // namespace spherenet
