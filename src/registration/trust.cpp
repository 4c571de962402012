// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/trust.hpp>

#include <spherenet/registration/pose_verifier.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace spherenet {
namespace {

// Least-squares rounds of the refit at the trust distance (it stops as soon as its inlier set stops growing).
constexpr int kRefitRounds = 10;

double smallest_principal_std(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : points) mean += q;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& q : points) cov += (q - mean) * (q - mean).transpose();
  cov /= static_cast<double>(points.size());
  const double smallest = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly).eigenvalues()(0);
  return std::sqrt(std::max(0.0, smallest));
}

}  // namespace

TrustEvidence trust_evidence(const Points& source, const Points& target, const Correspondences& correspondences,
                             const Eigen::Matrix4d& T, float inlier_distance) {
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  const float d2 = inlier_distance * inlier_distance;
  std::vector<Eigen::Vector3d> inliers;
  for (const Correspondence& c : correspondences) {
    const Point& s = source[static_cast<std::size_t>(c.source)];
    const Point& q = target[static_cast<std::size_t>(c.target)];
    if ((R * s + t - q).squaredNorm() <= d2) inliers.push_back(q.cast<double>());
  }
  TrustEvidence e;
  e.inliers = static_cast<int>(inliers.size());
  e.inlier_ratio = correspondences.empty() ? 0.0 : static_cast<double>(e.inliers) / correspondences.size();
  e.spread = smallest_principal_std(inliers);
  return e;
}

bool is_trusted(const TrustEvidence& e, const TrustRule& rule, double free_space_share) {
  return e.inliers >= rule.min_inliers && e.inlier_ratio >= rule.min_inlier_ratio && e.spread >= rule.min_spread &&
         !(free_space_share > rule.max_free_space_share);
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
