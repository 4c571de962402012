// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The verify stage: the estimator's pose and its best distinct hypotheses compete by evidence the
// correspondences alone do not see. Indoors, free space (a pose that lays one scan's surface into space the
// other sensor saw through is implausible); at street scale, surface overlap (pose_verifier.hpp has both
// scores). Each verifier is one class behind one interface.
#include <spherenet/features/describer.hpp>
#include <spherenet/registration/estimator.hpp>
#include <spherenet/registration/pose_verifier.hpp>

#include <string>
#include <vector>

namespace spherenet {

/// The pipeline's current answer.
struct Pose {
  bool converged = false;
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  std::vector<int> inliers;  ///< indices into MatchSet::mutual
  std::string estimator;     ///< whose hypothesis it is
};
Pose pose_of(const Estimate& estimate);

/// What the verify stage compared and kept.
struct VerifyReport {
  std::string method;              ///< "free_space" or "overlap"; empty: no verification ran
  int candidates = 0;              ///< hypotheses compared
  double overlap = -1.0;           ///< overlap: the kept pose's surface overlap (share)
  double free_space_share = -1.0;  ///< free space: the kept pose's violating share
  bool changed = false;            ///< it kept another pose than the estimator's
  double seconds = 0.0;
};

class HypothesisVerifier {
 public:
  virtual ~HypothesisVerifier() = default;
  virtual std::string name() const = 0;
  /// Distinct hypotheses the estimator should keep for this stage.
  virtual int keep_hypotheses() const = 0;
  /// The surface of a cloud this verifier scores against (stored in Features::surface); empty: none needed.
  virtual Points surface(const Points& cloud, float threshold) const { return {}; }
  /// The kept pose among `pose` (the estimator's, which wins ties) and the estimate's hypotheses.
  virtual Pose select(const Features& source, const Features& target, const MatchSet& matches, const Estimate& estimate,
                      Pose pose, float threshold, VerifyReport& report) const = 0;
};

/// Free-space re-ranking (FreeSpaceConfig); skipped under min_keypoints or where a cloud's viewpoint cannot
/// be its sensor (a file in a world or georeferenced frame, recentred).
class FreeSpaceVerifier final : public HypothesisVerifier {
 public:
  FreeSpaceVerifier(FreeSpaceConfig config, int refine_rounds) : config_(config), refine_rounds_(refine_rounds) {}
  std::string name() const override { return "free_space"; }
  int keep_hypotheses() const override { return config_.top_k; }
  Pose select(const Features& source, const Features& target, const MatchSet& matches, const Estimate& estimate,
              Pose pose, float threshold, VerifyReport& report) const override;

 private:
  FreeSpaceConfig config_;
  int refine_rounds_;
};

/// Surface-overlap verification (VerifyConfig), the street-scale default.
class OverlapVerifier final : public HypothesisVerifier {
 public:
  explicit OverlapVerifier(VerifyConfig config) : config_(config) {}
  std::string name() const override { return "overlap"; }
  int keep_hypotheses() const override { return config_.top_k; }
  Points surface(const Points& cloud, float threshold) const override;
  Pose select(const Features& source, const Features& target, const MatchSet& matches, const Estimate& estimate,
              Pose pose, float threshold, VerifyReport& report) const override;

 private:
  VerifyConfig config_;
};

}  // namespace spherenet
