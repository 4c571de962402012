// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Cloud-level hypothesis verification (issue 11). Every estimator here ranks its hypotheses by the number
// of correspondences within the inlier threshold. On low-overlap pairs that count is often larger for a
// wrong pose (repeated furniture, walls, floors) than for the true one. This module keeps the best few
// DISTINCT hypotheses an estimator generates (PosePool) and re-ranks them by how much of the source surface
// the pose lays onto the target surface (SurfaceOverlap), a quantity the correspondences do not see.
//
//   * PosePool: an online top-`capacity` list of distinct poses by inlier count. Two poses are the same
//     when their relative rotation is below `same_rotation_deg` and their translations differ by less than
//     `same_translation` (m); a better pose of the same cluster replaces it. Deterministic: ties keep the
//     earlier pose, and the list order depends only on the order of add() calls.
//   * SurfaceOverlap: the target surface as a dense occupancy grid of cell h = tau / 2, dilated by a ball
//     of radius tau (cell centres), built once per pair; a transformed source sample is "on" the target
//     when its cell is marked (within about tau of a target point, +- one cell diagonal). fraction(T) is
//     the share of (at most max_source_points, evenly strided) source samples on the target.
//   * choose_by_overlap: among the candidates whose inlier count is at least min_inlier_share x the largest
//     count among them, the one with the largest score, overlap x inliers (or the overlap alone); ties: more
//     inliers, then the earlier candidate.
// Measured on the seed-5151 tuning set (README "Low overlap"): the overlap alone of all surface points
// prefers wrong poses (walls and floors align under 90/180 deg turns of a room), the overlap of structured
// points (min_variation 0.04) weighted by the inlier count registers the most pairs.
#include <spherenet/types.hpp>

#include <memory>
#include <vector>

namespace spherenet {

/// Cloud-level verification settings (RegistrarConfig::verify). top_k = 0: off (the inlier count alone
/// decides, as before).
struct VerifyConfig {
  int top_k = 0;                        ///< distinct hypotheses per estimator re-ranked by surface overlap (0: off)
  float distance_ratio = 1.0f;          ///< overlap distance tau = this x the inlier threshold
  float voxel_ratio = 1.0f;             ///< surfaces are voxel-downsampled at this x the inlier threshold
  float min_variation = 0.04f;          ///< > 0: only structured points score (surface variation l0 / (l0 + l1 + l2)
                                        ///< of their neighbourhood at least this; planes ~0, edges/clutter up to 1/3)
  float variation_radius_ratio = 2.0f;  ///< that neighbourhood: radius = this x the inlier threshold
  int max_source_points = 3000;         ///< source samples scored per hypothesis (evenly strided)
  double min_inlier_share = 0.25;       ///< a candidate needs at least this x the best candidate's inlier count
  bool overlap_only = false;            ///< score = the overlap alone (default: overlap x inliers)
  bool inliers_only = false;            ///< score = the inlier count alone (useful with candidate_k)
  int candidate_k = 0;             ///< > 0: the score's inlier count is over the top-k candidates of both directions
                                   ///< (match_candidates) instead of the mutual matches; 0: the mutual matches
  double same_rotation_deg = 5.0;  ///< PosePool: poses closer than this (and same_translation) are one
  double same_translation = 0.10;  ///< m
  int refine_rounds = 10;          ///< least-squares refits of each candidate on its inliers
};

/// Throws InputError for settings no verification can use (negative top_k, non-positive ratios, ...).
void check_verify_config(const VerifyConfig& config);

struct PoseCandidate {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  int inliers = 0;        ///< correspondences within the inlier threshold (as the estimator counted them)
  double overlap = -1.0;  ///< SurfaceOverlap::fraction, once scored (-1: not scored)
  int source = 0;         ///< caller's tag (e.g. 0 = RANSAC, 1 = SC2)
};

class PosePool {
 public:
  PosePool(int capacity, double same_rotation_deg = 5.0, double same_translation = 0.10);
  /// Offers a pose; kept if it is among the `capacity` best distinct ones by inlier count so far.
  void add(const Eigen::Matrix4d& T, int inliers, int source = 0);
  /// The kept poses, most inliers first (ties: the earlier offered).
  std::vector<PoseCandidate> sorted() const;
  int capacity() const { return capacity_; }
  /// The smallest count a new distinct pose needs to enter (0 while the pool is not full).
  int entry_count() const;

 private:
  struct Entry {
    PoseCandidate pose;
    long order = 0;
  };
  bool same(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) const;
  int capacity_;
  double cos_half_angle_;  // same rotation: |quaternion dot| > this
  double same_t2_;
  long next_order_ = 0;
  std::vector<Entry> entries_;
};

class SurfaceOverlap {
 public:
  /// Builds the target grid; `tau` > 0 (m). Empty clouds give fraction 0 for every pose.
  SurfaceOverlap(const Points& source_surface, const Points& target_surface, float tau, int max_source_points = 3000);
  ~SurfaceOverlap();
  SurfaceOverlap(const SurfaceOverlap&) = delete;
  SurfaceOverlap& operator=(const SurfaceOverlap&) = delete;
  /// Share of the source samples that T lays within about tau of the target surface, in [0, 1].
  double fraction(const Eigen::Matrix4d& T) const;
  int num_samples() const;

 private:
  struct Grid;
  std::unique_ptr<Grid> grid_;
  Points samples_;
};

/// Voxel-downsampled copy of a cloud for the verification (voxel = voxel_ratio x threshold), without its
/// near-planar points when min_variation > 0 (walls and floors align under many wrong poses).
Points verification_surface(const Points& cloud, const VerifyConfig& config, float inlier_threshold);

/// Least-squares refit of T on the correspondences within `threshold` of it, repeated while the inlier set
/// grows (at most `rounds`); returns the inliers (indices into `correspondences`) of the final T.
/// Indices of the correspondences that T_target_source maps closer than `threshold` (strictly).
std::vector<int> correspondence_inliers(const Points& source, const Points& target,
                                        const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                        float threshold);

std::vector<int> refine_on_inliers(const Points& source, const Points& target, const Correspondences& correspondences,
                                   float threshold, int rounds, Eigen::Matrix4d& T);

/// Index of the chosen candidate (see the file comment) after scoring every candidate's overlap; -1 for an
/// empty list.
/// `support` (optional, one per candidate): the inlier count the score uses (e.g. over a candidate list);
/// min_inlier_share always applies to PoseCandidate::inliers.
int choose_by_overlap(std::vector<PoseCandidate>& candidates, const SurfaceOverlap& overlap, double min_inlier_share,
                      bool overlap_only = false, bool inliers_only = false, const std::vector<int>* support = nullptr);

}  // namespace spherenet
