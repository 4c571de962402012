// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The one place that sees Ceres: the least-squares problem of the pose graph.
#include <spherenet/multiway/pose_graph.hpp>

#include <vector>

namespace spherenet {

using PoseList = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

/// Refines `poses` (T_anchor_scan per scan, the start values) over the Kept edges: each edge's residual is
/// the (rotation, translation) error of T_i_j against poses i and j, whitened by its information, under a
/// Huber loss; the scans in `fixed` (one per component) are held.
void optimise_poses(const std::vector<GraphEdge>& edges, const std::vector<int>& fixed, const PoseGraphConfig& config,
                    PoseList& poses);

}  // namespace spherenet
