// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The pose graph of a scene: one node per scan, one edge per registered pair. Trusted edges enter a
// least-squares problem over SE(3) (Ceres, in src/multiway/ceres_graph.cpp only), with the untrusted edges
// that cycles confirm (corroboration.hpp); edges that disagree with the optimised poses beyond a bound are
// dropped one at a time, worst first, and the graph re-optimised.
#include <spherenet/types.hpp>

#include <string>
#include <vector>

namespace spherenet {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// What became of an edge in the graph.
enum class EdgeStatus {
  Kept,          ///< in the final optimisation
  NotConverged,  ///< the pair gave no transform
  Untrusted,     ///< the pairwise verdict did not trust it: never entered the graph
  Inconsistent,  ///< dropped: it disagreed with the optimised poses of the other edges (see reason)
};
std::string to_string(EdgeStatus status);  ///< "kept", "not_converged", "untrusted", "inconsistent"

/// One registered pair: T_i_j maps points of scan j into scan i's frame (i < j).
struct GraphEdge {
  int i = -1;
  int j = -1;
  Eigen::Matrix4d T_i_j = Eigen::Matrix4d::Identity();
  /// (rotation, translation) information of the error of T_i_j, acting on points in scan i's frame, in
  /// units of the trust distance (edge_information.hpp)
  Matrix6d information = Matrix6d::Zero();
  bool converged = false;
  bool trusted = false;
  double confidence = 0.0;
  int num_inliers = 0;
  double inlier_ratio = 0.0;
  double overlap = 0.0;  ///< share of scan j's keypoints with a correspondence within the trust distance
  Eigen::Vector3d inlier_centroid = Eigen::Vector3d::Zero();  ///< of the inliers, in scan i's frame
  EdgeStatus status = EdgeStatus::Untrusted;
  /// Kept though the pairwise verdict did not trust it: cycles of other edges confirm it (corroboration.hpp)
  bool corroborated = false;
  /// T_i_j, information and inlier_centroid are those of the dense re-registration of the scans from the
  /// graph's poses (edge_refinement.hpp), not of the pairwise result
  bool refined = false;
  int refined_points = 0;             ///< with refined: the overlap points behind the information
  std::string reason;                 ///< why it was dropped (empty when kept)
  double residual_rotation_deg = -1;  ///< against the final poses (-1: its scans are not both posed)
  double residual_translation = -1;   ///< displacement (m) at the inlier centroid against the final poses
};

struct PoseGraphConfig {
  /// An edge is inconsistent when, after optimisation, T_i_j differs from T_map_i^-1 T_map_j by more than
  /// this rotation (deg) ...
  double max_rotation_deg = 10.0;
  /// ... or moves its inlier centroid by more than this many support radii R.
  double max_translation_radii = 0.5;
  /// Huber width on an edge's rms displacement in trust distances: a wrong edge that survives the verdict
  /// pulls linearly, not quadratically, until the rejection removes it.
  double huber_width = 1.0;
  int max_iterations = 100;  ///< Ceres iterations per optimisation
  /// Untrusted edges from this confidence on are kept where cycles confirm them (corroboration.hpp). Negative:
  /// solve_pose_graph corroborates none, and SceneRegistrar uses the pairwise verdict's corroboration
  /// threshold (Registrar::corroboration_threshold: the confidence model's at 99.5% fitting precision).
  double corroboration_confidence = -1.0;
  /// ... and from this many inliers on: cycles stand in for the stricter confidence and the surface's spread,
  /// not for the number of inliers (the pairwise verdict's own minimum, models/confidence.json). Two wrong edges of 4
  /// and 8 inliers that agree turned one synthetic room by 90 degrees.
  int corroboration_min_inliers = 10;
};

/// The optimised scene. Components come from the kept edges; component 0 is the largest (ties: the one
/// with the lowest scan), numbered by size; a scan no kept edge joins has component -1.
struct GraphSolution {
  std::vector<int> component;                                                             ///< per scan
  std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> T_anchor_scan;  ///< per scan
  std::vector<int> anchor;       ///< per component: its lowest scan, whose frame its poses are in
  std::vector<GraphEdge> edges;  ///< the input edges with status, reason and residuals filled in
  int optimisations = 0;         ///< Ceres runs (1 + one per dropped edge)
};

/// Optimises the scene of `num_scans` scans; `radius` is R (m), the unit of the translation bound. The edges'
/// status comes from their pairwise verdict (and corroboration.hpp).
GraphSolution solve_pose_graph(int num_scans, std::vector<GraphEdge> edges, double radius,
                               const PoseGraphConfig& config = {});
/// The same over the edges' status as given (the Kept edges enter), e.g. after their transforms were refined.
GraphSolution optimise_graph(int num_scans, std::vector<GraphEdge> edges, double radius,
                             const PoseGraphConfig& config = {});

}  // namespace spherenet
