// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Graph helpers of the pose graph that need no optimiser: connected components and initial poses.
#include <spherenet/multiway/pose_graph.hpp>

#include <vector>

namespace spherenet {

/// Component per scan from the edges whose status is Kept (union-find): numbered by size, largest first
/// (ties: lowest scan first); -1 for a scan no kept edge touches.
std::vector<int> kept_components(int num_scans, const std::vector<GraphEdge>& edges);

/// Initial poses: from each component's lowest scan (identity) along a maximum-confidence spanning tree of
/// its kept edges (Prim). Scans outside any component keep the identity.
std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> spanning_tree_poses(
    int num_scans, const std::vector<GraphEdge>& edges, const std::vector<int>& component);

/// Rotation angle (deg) of T_i_j^-1 T_map_i^-1 T_map_j, and the displacement (m) that error gives the
/// edge's inlier centroid.
struct EdgeResidual {
  double rotation_deg = 0.0;
  double translation = 0.0;
};
EdgeResidual edge_residual(const GraphEdge& edge, const Eigen::Matrix4d& T_map_i, const Eigen::Matrix4d& T_map_j);

}  // namespace spherenet
