// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Registration benchmark metrics, exactly as specified in reference/SPHERENET_NOTES.md
// ("Evaluation protocol"). Conventions:
//   * T_gt maps the SOURCE cloud into the TARGET frame. For a 3DMatch gt.log entry "i j N", source =
//     cloud_bin_j and target = cloud_bin_i, so the gt.log matrix is T_gt as it stands.
//   * Inlier ratio (IR): share of correspondences (s, t) with |T_gt * s - t| <= tau1 (0.10 m).
//   * Feature-match recall (FMR): share of pairs with IR > tau2 (5%).
//   * Official 3DMatch RR: E = inv(T_gt) * T_est; xi = [t(E); q_xyz(E)] with q the ordinary (Hamilton,
//     Eigen) unit quaternion of E's rotation taken with w >= 0; err = xi^T Info xi / Info(0,0);
//     registered if err <= 0.2^2. (MATLAB's dcm2quat returns the conjugate, hence the official code's
//     "-q(2:4)"; with an ordinary quaternion the sign is +.)
//   * RRE = acos((tr(R_est^T R_gt) - 1) / 2) in degrees, RTE = |t_est - t_gt|.
//   * KITTI success: RTE < 2 m and RRE < 5 deg.
#include <spherenet/registration/confidence.hpp>
#include <spherenet/registration/pose_error.hpp>
#include <spherenet/types.hpp>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace spherenet::eval {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct MetricThresholds {
  double inlier_distance = 0.10;  ///< tau1, metres
  double inlier_ratio = 0.05;     ///< tau2
  double rr_rmse = 0.2;           ///< official RR: err <= rr_rmse^2
  double kitti_rte = 2.0;         ///< metres
  double kitti_rre_deg = 5.0;
};

/// |T_gt * s - t| for every correspondence (source/target keypoint indices), in correspondence order.
std::vector<float> correspondence_residuals(const Points& source_keypoints, const Points& target_keypoints,
                                            const Correspondences& correspondences, const Eigen::Matrix4d& T_gt);

/// Share of residuals <= tau1; 0 for an empty list.
double inlier_ratio(const std::vector<float>& residuals, double tau1);

/// The 6-vector [t(E); q_xyz(E)] of the official metric for E = inv(T_gt) * T_est (w >= 0).
Vector6d official_error_vector(const Eigen::Matrix4d& T_gt, const Eigen::Matrix4d& T_est);

/// xi^T Info xi / Info(0,0). Throws InputError if Info(0,0) <= 0.
double official_rr_error(const Eigen::Matrix4d& T_gt, const Eigen::Matrix4d& T_est, const Matrix6d& info);

using spherenet::rotation_error_deg;  // registration/pose_error.hpp
using spherenet::translation_error;

bool kitti_success(double rte, double rre_deg, const MetricThresholds& th = {});

/// Everything measured on one pair.
struct PairMetrics {
  std::string scene;
  int i = -1, j = -1;        ///< gt.log ids: target i, source j
  int num_fragments = 0;     ///< N of the gt.log header (written back into estimates/)
  bool consecutive = false;  ///< j - i <= 1: excluded from the official RR
  bool has_info = false;
  double overlap = -1.0;   ///< from gt_overlap.log; < 0 unknown
  bool evaluated = false;  ///< false: a fragment was missing (listed, never dropped silently)
  std::string skip_reason;
  int num_correspondences = 0;
  int num_gt_inliers = 0;  ///< residual <= tau1
  double inlier_ratio = 0.0;
  bool feature_match = false;  ///< IR > tau2
  bool converged = false;
  double rr_error = -1.0;   ///< official error (if has_info and converged)
  bool registered = false;  ///< official criterion (any pair with Info; "official RR" counts the
                            ///< non-consecutive ones)
  double rre_deg = -1.0, rte = -1.0;
  Eigen::Matrix4d T_est = Eigen::Matrix4d::Identity();  ///< the estimate (source -> target), when converged
  bool kitti_ok = false;
  int ransac_inliers = 0;  ///< the estimator's own evidence (what the trust rule sees)
  double ransac_inlier_ratio = 0.0;
  bool trusted = false;                      ///< the Registrar's verdict
  double confidence = 0.0;                   ///< and its confidence
  int trust_inliers = 0;                     ///< its evidence: correspondences within TrustRule::inlier_distance
  double inlier_spread = 0.0;                ///< and their smallest principal std (m)
  double free_space_share = -1.0;            ///< the kept pose's free-space share (-1: the re-ranking did not run)
  ConfidenceFeatures confidence_features{};  ///< what the confidence model saw (zeros unless converged)
  int keypoints_used = 0;                    ///< keypoints of the round whose result this is (keypoint rounds)
  double seconds_match = 0.0, seconds_ransac = 0.0, seconds_align = 0.0;
  std::vector<float> residuals;  ///< kept for the tau1/tau2 curves
};

/// Fills the metric fields of `pm` from one alignment. `T_est` is ignored unless `converged`.
void score_pair(PairMetrics& pm, const Points& source_keypoints, const Points& target_keypoints,
                const Correspondences& correspondences, bool converged, const Eigen::Matrix4d& T_est,
                const Eigen::Matrix4d& T_gt, const Matrix6d* info, const MetricThresholds& th = {});

/// Aggregate figures over a set of pairs (one scene, or all pairs pooled). Fractions in [0, 1];
/// NaN when a figure has no pair to count (e.g. official RR without gt.info).
struct Summary {
  int num_pairs = 0;      ///< listed pairs
  int num_evaluated = 0;  ///< with both fragments present
  int num_rr_pairs = 0;   ///< non-consecutive with Info (official RR denominator)
  double fmr = 0.0;
  double inlier_ratio = 0.0;        ///< mean IR over evaluated pairs
  double rr_official = 0.0;         ///< non-consecutive pairs; missing fragments count as failures
  double rr_all = 0.0;              ///< same criterion over every pair with Info
  double rre_deg = 0.0, rte = 0.0;  ///< means over the successful pairs: officially registered where the
                                    ///< pair has Info, KITTI criterion otherwise
  double kitti_success = 0.0;
  double seconds_align = 0.0;  ///< mean matching + RANSAC seconds per pair
};

/// Pooled over the given pairs. Pairs with evaluated == false count as failures in FMR and RR (they
/// are in the benchmark) but not in the IR mean.
Summary summarize(const std::vector<const PairMetrics*>& pairs, const MetricThresholds& th = {});

struct SceneSummaries {
  std::vector<std::string> scenes;  ///< in first-seen order
  std::vector<Summary> per_scene;
  Summary scene_mean;  ///< unweighted mean of the per-scene figures
  Summary pooled;      ///< every pair counted once
};
SceneSummaries summarize_by_scene(const std::vector<PairMetrics>& pairs, const MetricThresholds& th = {});

/// FMR recomputed from stored residuals at other thresholds (tau1 curve at fixed tau2 and vice versa).
double fmr_at(const std::vector<const PairMetrics*>& pairs, double tau1, double tau2);

}  // namespace spherenet::eval
