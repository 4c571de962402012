// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Compatibility-guided rigid estimation over a correspondence list, after SC2-PCR (Chen, Sun, Yang, Tao,
// "SC^2-PCR: A Second Order Spatial Compatibility for Efficient and Robust Point Cloud Registration",
// CVPR 2022). Built for low overlap, where the true matches are a few percent of the list and a random
// 3-sample RANSAC rarely draws three of them:
//
//   1. candidates: the `max_candidates` correspondences with the smallest descriptor distance (ties: list
//      order; or the first ones of the list, see rank_by_distance). The cap bounds the N x N graph: 3000 candidates = 9
//      M pairs, ~0.05 s on 2 cores.
//   2. first-order compatibility of candidates i, j: C_ij = 1 if | |s_i - s_j| - |t_i - t_j| | < tau, with
//      tau = compatibility_ratio x inlier_threshold (default 2 x 0.05 m = 0.10 m, SC2-PCR's 3DMatch d_thr:
//      two inliers, each within the threshold, differ by up to 2x it in pairwise distance), and the soft
//      score S_ij = max(0, 1 - d_ij^2 / tau^2) on compatible pairs.
//   3. seeds: the leading eigenvector of S (power iteration) scores every candidate; non-maximum
//      suppression keeps those whose score is the largest among the candidates whose source keypoint lies
//      within nms_radius_ratio x inlier_threshold (0.10 m); the best seed_ratio x N (20%) of them are seeds.
//   4. per seed, a consensus set from second-order compatibility SC2 = C o (C C) (the number of
//      candidates compatible with both): stage 1 takes the seed and its k1 - 1 = 29 compatible candidates
//      of largest SC2 with it; stage 2 recomputes C and SC2 inside that set and keeps the seed and the
//      k2 - 1 = 19 best; their weights are the leading eigenvector of the set's soft compatibility (local
//      spectral matching), and a weighted Kabsch/Umeyama fit in double gives the seed's hypothesis. A set
//      whose source points are collinear (second principal std < min_spread_ratio x inlier_threshold) gives
//      no hypothesis.
//   5. verification: every hypothesis is scored by PCL's SampleConsensusModelRegistration::countWithinDistance
//      over ALL correspondences (not only the candidates; or over a separate verification list) at
//      inlier_threshold, the count PCL's RANSAC uses;
//      the most inliers wins (ties: the better-ranked seed).
//   6. the winner is refit by least squares on its inliers, repeated while the inlier set grows (as the
//      RANSAC refit does).
//
// No random numbers are drawn: the result depends only on the input (and is the same for any thread count;
// the OpenMP loops write per-item results and every reduction runs in a fixed order).
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

struct CompatConfig {
  int max_candidates = 3000;         ///< graph size cap (best by descriptor distance); cost grows as N^2
  float compatibility_ratio = 2.0f;  ///< tau = this x inlier_threshold
  float nms_radius_ratio = 2.0f;     ///< seed NMS radius (source space) = this x inlier_threshold
  double seed_ratio = 0.2;           ///< at most this share of the candidates become seeds (at least 1)
  int k1 = 30;                       ///< stage-1 consensus size (seed included)
  int k2 = 20;                       ///< stage-2 consensus size (seed included)
  int power_iterations = 20;         ///< leading eigenvector: at most this many power iterations
  float min_spread_ratio = 0.1f;     ///< collinear-set test: 2nd principal std >= this x inlier_threshold
  int refine_rounds = 10;            ///< least-squares refits of the winner while its inlier set grows
  bool local_refit = false;          ///< every hypothesis: one least-squares refit on its own inliers, kept
                                     ///< if PCL's count grows (LO-RANSAC-style; doubles the verification cost)
  bool rank_by_distance = true;      ///< false: the list order is the candidates' priority (the caller
                                     ///< ranked it, e.g. mutual matches first, then by Lowe's ratio)
  int keep_hypotheses = 0;           ///< > 0: CompatResult::hypotheses keeps the best this many distinct seed
                                     ///< hypotheses by inlier count (PosePool, 5 deg / 0.10 m)
};

struct CompatResult {
  bool converged = false;  ///< false: no hypothesis with >= 3 inliers (T_target_source is then identity)
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  std::vector<int> inliers;  ///< indices into the full correspondence list (ascending), |T s - t| < threshold
  int num_candidates = 0;    ///< correspondences in the graph (<= max_candidates)
  int num_seeds = 0;
  int num_hypotheses = 0;                 ///< seeds whose consensus set gave a non-degenerate fit
  int best_seed_inliers = 0;              ///< the winning hypothesis' count before the refit
  std::vector<PoseCandidate> hypotheses;  ///< keep_hypotheses > 0: seed fits (not refit), most inliers
                                          ///< first; source tag 1
};

/// Throws InputError for a threshold or configuration no estimation can use (non-positive threshold, caps
/// or set sizes below 3, seed_ratio outside (0, 1], ...). estimate_rigid_compat and the Registrar call it.
void check_compat_config(const CompatConfig& config, float inlier_threshold);

/// SC2-PCR-style estimation of T_target_source from `correspondences` between `source` and `target`
/// keypoints (see the file comment). Fewer than 3 correspondences, or none consistent, give
/// converged = false. Throws InputError (check_compat_config), std::out_of_range for a correspondence index outside its
/// keypoint set. `num_threads` <= 0: resolve_threads (OMP_NUM_THREADS / all cores).
CompatResult estimate_rigid_compat(const Points& source, const Points& target, const Correspondences& correspondences,
                                   float inlier_threshold, const CompatConfig& config = {}, int num_threads = 0);

/// The same with two lists: the graph is built from `candidates` (e.g. top-k matches of both directions,
/// ranked by the caller with rank_by_distance = false) and every hypothesis is verified over all of
/// `verification` (e.g. the mutual matches RANSAC sees); inliers index `verification`.
CompatResult estimate_rigid_compat(const Points& source, const Points& target, const Correspondences& candidates,
                                   const Correspondences& verification, float inlier_threshold,
                                   const CompatConfig& config = {}, int num_threads = 0);

/// Inliers of T over all correspondences at `threshold`, counted by PCL's SampleConsensusModelRegistration
/// (|T s - t|^2 < threshold^2): the one count every estimator's hypothesis is verified and compared by.
std::vector<int> registration_inliers(const Points& source, const Points& target,
                                      const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                      float threshold);

}  // namespace spherenet
