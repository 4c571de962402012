// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/registration/estimator.hpp>
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <vector>

namespace spherenet {

struct RansacConfig {
  int max_iterations = 50000;
  float inlier_threshold = 0.05f;  ///< metres; a correspondence is an inlier if |T s - t| <= this
  double confidence = 0.999;       ///< early stop once this probability of an all-inlier sample is reached
  bool refine = true;              ///< least-squares refit on the inliers (repeated while the set grows)
  /// Degenerate-sample rule. <= 0: PCL's own (every pair of the 3 source points farther apart than the mean
  /// principal standard deviation of all source points, ~0.7 m for a room fragment: triples inside a small
  /// overlap are never drawn). > 0: every pair of the sample farther apart than this in the source and in
  /// the target (m).
  float min_sample_distance = 0.f;
  /// > 0: RansacResult::hypotheses keeps the best this many distinct sampled models by PCL's inlier count
  /// (PosePool, 5 deg / 0.10 m), for a later verification (RegistrarConfig::verify). 0: none kept.
  int keep_hypotheses = 0;
  /// Diagnostics: when set, every scored sample model is appended here with its count (not the refit).
  std::vector<PoseCandidate>* hypothesis_log = nullptr;
};

struct RansacResult {
  bool converged = false;  ///< false: no model was found; T_target_source is then meaningless (identity)
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  std::vector<int> inliers;  ///< indices into the correspondence list
  int iterations = 0;
  std::vector<PoseCandidate> hypotheses;  ///< keep_hypotheses > 0: sampled models, most inliers first (raw,
                                          ///< not refit); source tag 0
};

/// Correspondence RANSAC (PCL SampleConsensusModelRegistration + RandomSampleConsensus, seeded) over
/// `correspondences` between source and target keypoints, then a least-squares (Umeyama) refit.
/// The same `seed` gives the same result.
RansacResult estimate_rigid_ransac(const Points& source, const Points& target, const Correspondences& correspondences,
                                   const RansacConfig& config = {}, std::uint64_t seed = 42);

/// The classic estimator behind the Estimator interface: estimate_rigid_ransac over the mutual matches at the
/// stage's threshold, seeded.
class RansacEstimator final : public Estimator {
 public:
  RansacEstimator(RansacConfig config, std::uint64_t seed) : config_(config), seed_(seed) {}
  std::string name() const override { return "ransac"; }
  Estimate estimate(const Points& source, const Points& target, const MatchSet& matches, float threshold,
                    int keep_hypotheses) const override;

 private:
  RansacConfig config_;
  std::uint64_t seed_;
};

/// Least-squares rigid transform (Umeyama, no scale) mapping src[i] onto dst[i].
Eigen::Matrix4d fit_rigid(const Points& src, const Points& dst);

}  // namespace spherenet
