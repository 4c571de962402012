// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The estimate stage: correspondences in, rigid transform out. Every estimator implements one interface,
// so the registrar composes them (a primary with a fallback) without knowing which is which; a new
// estimator is one new class.
#include <spherenet/registration/matcher.hpp>
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/types.hpp>

#include <memory>
#include <string>
#include <vector>

namespace spherenet {

/// Counters an estimator reports about its search (zero where it does not apply).
struct EstimateStats {
  int ransac_iterations = 0;  ///< RANSAC: iterations run (its confidence test stops it before the cap)
  int mac_candidates = 0;     ///< MAC: correspondences in its graph
  long mac_cliques = 0;       ///< MAC: maximal cliques found
  int mac_hypotheses = 0;     ///< MAC: clique fits that gave a transform
  double ransac_seconds = 0.0;
  double mac_seconds = 0.0;
};

struct Estimate {
  bool converged = false;  ///< false: no model; T_target_source is then not a result
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  std::vector<int> inliers;                ///< indices into MatchSet::mutual
  std::string estimator;                   ///< whose model this is ("mac", "ransac")
  bool fallback = false;                   ///< the primary found nothing; the fallback's model is used
  std::vector<PoseCandidate> hypotheses;   ///< the best distinct raw hypotheses (keep_hypotheses > 0)
  std::vector<std::string> hypothesis_by;  ///< who made hypotheses[i] (same length)
  EstimateStats stats;
};

class Estimator {
 public:
  virtual ~Estimator() = default;
  /// "mac", "ransac": the --estimator value and the JSON name.
  virtual std::string name() const = 0;
  /// k of the top-k candidates this estimator wants from the match stage (0: the mutual matches only).
  virtual int candidate_k() const { return 0; }
  /// T_target_source from the keypoints and their matches; inliers at `threshold` (m) over matches.mutual.
  /// `keep_hypotheses` > 0: also the best that many distinct raw hypotheses, for the verify stage.
  virtual Estimate estimate(const Points& source, const Points& target, const MatchSet& matches, float threshold,
                            int keep_hypotheses) const = 0;
};

/// An estimate by `estimator` (every hypothesis tagged with its name).
Estimate make_estimate(const std::string& estimator, bool converged, const Eigen::Matrix4d& T_target_source,
                       std::vector<int> inliers, std::vector<PoseCandidate> hypotheses);

/// Runs `primary`; where it finds no model, `fallback`, whose hypotheses come first in the result.
class FallbackEstimator final : public Estimator {
 public:
  FallbackEstimator(std::unique_ptr<Estimator> primary, std::unique_ptr<Estimator> fallback);
  std::string name() const override { return primary_->name(); }
  int candidate_k() const override;
  Estimate estimate(const Points& source, const Points& target, const MatchSet& matches, float threshold,
                    int keep_hypotheses) const override;

 private:
  std::unique_ptr<Estimator> primary_, fallback_;
};

/// Inliers of T over all correspondences at `threshold`, counted by PCL's SampleConsensusModelRegistration
/// (|T s - t|^2 < threshold^2): the one count every estimator's hypothesis is verified and compared by.
std::vector<int> registration_inliers(const Points& source, const Points& target,
                                      const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                      float threshold);

}  // namespace spherenet
