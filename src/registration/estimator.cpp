// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/estimator.hpp>

#include "registration/compat_graph.hpp"
#include "util/pcl_quiet.hpp"

#include <algorithm>
#include <utility>

namespace spherenet {

FallbackEstimator::FallbackEstimator(std::unique_ptr<Estimator> primary, std::unique_ptr<Estimator> fallback)
    : primary_(std::move(primary)), fallback_(std::move(fallback)) {}

int FallbackEstimator::candidate_k() const { return std::max(primary_->candidate_k(), fallback_->candidate_k()); }

Estimate FallbackEstimator::estimate(const Points& source, const Points& target, const MatchSet& matches,
                                     float threshold, int keep_hypotheses) const {
  Estimate first = primary_->estimate(source, target, matches, threshold, keep_hypotheses);
  if (first.converged) return first;
  Estimate second = fallback_->estimate(source, target, matches, threshold, keep_hypotheses);
  second.fallback = true;
  // The primary's hypotheses still compete in the verify stage, after the fallback's.
  second.hypotheses.insert(second.hypotheses.end(), first.hypotheses.begin(), first.hypotheses.end());
  second.hypothesis_by.insert(second.hypothesis_by.end(), first.hypothesis_by.begin(), first.hypothesis_by.end());
  const EstimateStats fallback_stats = second.stats;
  second.stats = first.stats;
  second.stats.ransac_iterations += fallback_stats.ransac_iterations;
  second.stats.ransac_seconds += fallback_stats.ransac_seconds;
  second.stats.mac_seconds += fallback_stats.mac_seconds;
  return second;
}

Estimate make_estimate(const std::string& estimator, bool converged, const Eigen::Matrix4d& T_target_source,
                       std::vector<int> inliers, std::vector<PoseCandidate> hypotheses) {
  Estimate e;
  e.estimator = estimator;
  e.converged = converged;
  e.T_target_source = T_target_source;
  e.inliers = std::move(inliers);
  e.hypotheses = std::move(hypotheses);
  e.hypothesis_by.assign(e.hypotheses.size(), estimator);
  return e;
}

std::vector<int> registration_inliers(const Points& source, const Points& target,
                                      const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                      float threshold) {
  if (correspondences.empty()) return {};
  const PclQuiet quiet;
  return detail::Verifier(source, target, correspondences).select(T, threshold);
}

}  // namespace spherenet
