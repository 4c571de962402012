// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/hypothesis_verifier.hpp>

#include <spherenet/util/timer.hpp>

#include <utility>

namespace spherenet {
namespace {

// The poses a verifier compares: the estimator's first (so that it wins every tie), then each distinct raw
// hypothesis refit on its inliers over the mutual matches.
struct Candidates {
  std::vector<PoseCandidate> poses;
  std::vector<std::vector<int>> inliers;  // over MatchSet::mutual, one list per pose
  std::vector<std::string> by;
};

Candidates collect(const Features& source, const Features& target, const MatchSet& matches, const Estimate& e,
                   const Pose& pose, float threshold, int refine_rounds) {
  Candidates c;
  const auto add = [&c](const Eigen::Matrix4d& T, std::vector<int> in, const std::string& by) {
    c.poses.push_back({T, static_cast<int>(in.size()), -1.0, -1.0});
    c.inliers.push_back(std::move(in));
    c.by.push_back(by);
  };
  if (pose.converged) add(pose.T_target_source, pose.inliers, pose.estimator);
  for (std::size_t k = 0; k < e.hypotheses.size(); ++k) {
    Eigen::Matrix4d T = e.hypotheses[k].T;
    std::vector<int> in =
        refine_on_inliers(source.keypoints, target.keypoints, matches.mutual, threshold, refine_rounds, T);
    if (in.size() >= 3) add(T, std::move(in), e.hypothesis_by[k]);
  }
  return c;
}

// Each pose's inliers over `list` (the support the verifiers score).
std::vector<int> support_counts(const Features& source, const Features& target, const Correspondences& list,
                                const std::vector<PoseCandidate>& poses, float threshold) {
  std::vector<int> support;
  support.reserve(poses.size());
  for (const PoseCandidate& p : poses)
    support.push_back(
        static_cast<int>(correspondence_inliers(source.keypoints, target.keypoints, list, p.T, threshold).size()));
  return support;
}

// Candidate k as the pose; changed unless it is the estimator's own (index 0 when that converged).
Pose adopt(Candidates& c, int k, Pose pose, bool& changed) {
  changed = pose.converged ? k != 0 : true;
  if (!changed) return pose;
  const std::size_t i = static_cast<std::size_t>(k);
  pose.converged = true;
  pose.T_target_source = c.poses[i].T;
  pose.inliers = std::move(c.inliers[i]);
  pose.estimator = c.by[i];
  return pose;
}

}  // namespace

Pose pose_of(const Estimate& e) {
  Pose p;
  p.converged = e.converged;
  p.T_target_source = e.T_target_source;
  p.inliers = e.inliers;
  p.estimator = e.estimator;
  return p;
}

Pose FreeSpaceVerifier::select(const Features& source, const Features& target, const MatchSet& matches,
                               const Estimate& estimate, Pose pose, float threshold, VerifyReport& report) const {
  const std::size_t min_keypoints = static_cast<std::size_t>(config_.min_keypoints);
  if (source.keypoints.size() < min_keypoints || target.keypoints.size() < min_keypoints ||
      !plausible_viewpoint(source.keypoints, source.viewpoint) ||
      !plausible_viewpoint(target.keypoints, target.viewpoint))
    return pose;
  Stopwatch watch;
  Candidates c = collect(source, target, matches, estimate, pose, threshold, refine_rounds_);
  report.method = name();
  report.candidates = static_cast<int>(c.poses.size());
  if (c.poses.empty()) return pose;
  const float margin = config_.margin_ratio * threshold;
  const FreeSpace source_space(source.keypoints, source.viewpoint, config_.bin_deg, margin);
  const FreeSpace target_space(target.keypoints, target.viewpoint, config_.bin_deg, margin);
  for (PoseCandidate& p : c.poses)
    p.free_space = free_space_share(source_space, target_space, source.keypoints, target.keypoints, p.T);
  // Support over the list the estimator verified over (MAC's top-k candidates, else the mutual matches).
  const std::vector<int> support = support_counts(source, target, matches.verification(), c.poses, threshold);
  const int k = choose_by_free_space(c.poses, support, config_.min_inlier_share, config_.power);
  report.free_space_share = c.poses[static_cast<std::size_t>(k)].free_space;
  pose = adopt(c, k, std::move(pose), report.changed);
  report.seconds = watch.seconds();
  return pose;
}

Points OverlapVerifier::surface(const Points& cloud, float threshold) const {
  return verification_surface(cloud, config_, threshold);
}

Pose OverlapVerifier::select(const Features& source, const Features& target, const MatchSet& matches,
                             const Estimate& estimate, Pose pose, float threshold, VerifyReport& report) const {
  Stopwatch watch;
  Candidates c = collect(source, target, matches, estimate, pose, threshold, config_.refine_rounds);
  report.method = name();
  report.candidates = static_cast<int>(c.poses.size());
  if (!c.poses.empty()) {
    const Points& src = source.surface.empty() ? source.keypoints : source.surface;
    const Points& dst = target.surface.empty() ? target.keypoints : target.surface;
    const SurfaceOverlap overlap(src, dst, config_.distance_ratio * threshold, config_.max_source_points);
    const int k = choose_by_overlap(c.poses, overlap, config_.min_inlier_share);
    report.overlap = c.poses[static_cast<std::size_t>(k)].overlap;
    pose = adopt(c, k, std::move(pose), report.changed);
  }
  report.seconds = watch.seconds();
  return pose;
}

}  // namespace spherenet
