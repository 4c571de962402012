// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Cloud-level hypothesis verification. Every estimator here ranks its hypotheses by the number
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
// Measured on the seed-5151 tuning set (docs/results/estimator_ablation.md): the overlap alone of all surface points
// prefers wrong poses (walls and floors align under 90/180 deg turns of a room), the overlap of structured
// points (min_variation 0.04) weighted by the inlier count registers the most pairs.
#include <spherenet/types.hpp>

#include <memory>
#include <vector>

namespace spherenet {

/// Cloud-level verification settings (RegistrarConfig::verify). top_k = 0: off (the inlier count alone
/// decides).
struct VerifyConfig {
  int top_k = 0;                        ///< distinct hypotheses per estimator re-ranked by surface overlap (0: off)
  float distance_ratio = 1.0f;          ///< overlap distance tau = this x the inlier threshold
  float voxel_ratio = 1.0f;             ///< surfaces are voxel-downsampled at this x the inlier threshold
  float min_variation = 0.04f;          ///< > 0: only structured points score (surface variation l0 / (l0 + l1 + l2)
                                        ///< of their neighbourhood at least this; planes ~0, edges/clutter up to 1/3)
  float variation_radius_ratio = 2.0f;  ///< that neighbourhood: radius = this x the inlier threshold
  int max_source_points = 3000;         ///< source samples scored per hypothesis (evenly strided)
  double min_inlier_share = 0.25;       ///< a candidate needs at least this x the best candidate's inlier count
  double same_rotation_deg = 5.0;       ///< PosePool: poses closer than this (and same_translation) are one
  double same_translation = 0.10;       ///< m
  int refine_rounds = 10;               ///< least-squares refits of each candidate on its inliers
};

/// Free-space re-ranking (RegistrarConfig::free_space; applied when the surface-overlap verification is off).
/// Each cloud is taken as seen from its sensor, at its frame origin (3DMatch fragments are stored in their
/// first camera's frame, LiDAR scans in the scanner's). A pose that lays the source's points into space the
/// target sensor saw through (nearer to it than the target surface in that direction), or the target's into
/// the source's, is implausible however many correspondences agree with it: a room turned by 90 or 180 deg puts
/// its walls across the other scan's open space. The estimators' best `top_k` distinct hypotheses (and their
/// results), refit on their inliers, compete by support x (1 - violating share)^power, where support is the
/// inlier count over the list the estimator verified over (MAC: the top-3 candidates; else the mutual
/// matches) and the share is over both clouds' keypoints that fall in a direction holding a surface point.
/// Constants from the seed-5151 tuning set only (docs/results/estimator_ablation.md).
struct FreeSpaceConfig {
  int top_k = 10;             ///< distinct hypotheses per estimator re-ranked (0: off, the count decides)
  float margin_ratio = 3.0f;  ///< violating = nearer to the sensor than its surface by this x the inlier threshold
  float bin_deg = 1.0f;       ///< direction bins of the range image (degrees of azimuth and elevation)
  /// each cloud needs at least this many keypoints, else the count decides: range images of fewer are thin
  /// evidence (tuning set at 1000 keypoints: FPFH 3DMatch-range 83 -> 79 of 122 pairs with the re-ranking;
  /// bins widened for fewer keypoints did not help: a bin's nearest point is its near edge on grazing floors)
  int min_keypoints = 2000;
  double power = 4.0;              ///< score = support x (1 - violating share)^power
  double min_inlier_share = 0.25;  ///< a hypothesis needs at least this x the best one's inlier count
};

/// Throws InputError for settings the re-ranking cannot use.
void check_free_space_config(const FreeSpaceConfig& config);

/// Throws InputError for settings no verification can use (negative top_k, non-positive ratios, ...).
void check_verify_config(const VerifyConfig& config);

struct PoseCandidate {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  int inliers = 0;           ///< correspondences within the inlier threshold (as the estimator counted them)
  double overlap = -1.0;     ///< SurfaceOverlap::fraction, once scored (-1: not scored)
  double free_space = -1.0;  ///< violating share (free_space_share), once scored (-1: not scored)
};

/// Whether two poses are one: rotations within `same_rotation_deg` and translations within `same_translation`
/// (m) of each other. PosePool keeps only poses that are not; the verdict counts only those as rivals.
bool same_pose(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, double same_rotation_deg, double same_translation);

class PosePool {
 public:
  PosePool(int capacity, double same_rotation_deg = 5.0, double same_translation = 0.10);
  /// Offers a pose; kept if it is among the `capacity` best distinct ones by inlier count so far.
  void add(const Eigen::Matrix4d& T, int inliers);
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

/// A cloud as its sensor at `viewpoint` saw it: the nearest range in each direction bin (equal steps of azimuth
/// and elevation). Space nearer to the sensor than that surface, by more than `margin`, was seen through.
class FreeSpace {
 public:
  FreeSpace(const Points& cloud, const Eigen::Vector3f& viewpoint, float bin_deg, float margin);
  struct Count {
    long known = 0;      ///< points in a bin that holds a surface point
    long violating = 0;  ///< of those, nearer to the sensor than that surface by more than the margin
  };
  /// `points` mapped into this cloud's frame by T_this_points.
  Count count(const Points& points, const Eigen::Matrix4d& T_this_points) const;

 private:
  int bin_of(const Eigen::Vector3f& d, float& range) const;
  Eigen::Vector3f viewpoint_;
  float bin_rad_, margin_;
  int nu_, nv_;
  std::vector<float> nearest_;
};

/// Whether `viewpoint` can be the sensor of `cloud`: within twice the cloud's bounding-box diagonal of its
/// centroid (the free-space test assumes the sensor there).
bool plausible_viewpoint(const Points& cloud, const Eigen::Vector3f& viewpoint);

/// Violating share of a pose, both ways: the source points T lays into the target sensor's free space plus the
/// target points T^-1 lays into the source's, over those of both that fall in a bin holding a surface point
/// (0 when none does).
double free_space_share(const FreeSpace& source_space, const FreeSpace& target_space, const Points& source,
                        const Points& target, const Eigen::Matrix4d& T_target_source);

/// Index of the candidate with the largest support[k] x (1 - candidates[k].free_space)^power among those with at
/// least min_inlier_share x the most PoseCandidate::inliers (ties: more inliers, then the earlier); -1 for
/// an empty list. Every candidate's free_space must be scored.
int choose_by_free_space(const std::vector<PoseCandidate>& candidates, const std::vector<int>& support,
                         double min_inlier_share, double power);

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
