// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Dense refinement of a solved pose graph. A pairwise transform rests on keypoint inliers, good to a fraction
// of the trust distance, and the map's accuracy is bounded by it. Each kept edge is registered again by
// point-to-plane ICP on the two scans' points, starting from the relative pose the graph gives; its
// information then comes from the dense overlap, and the graph is optimised again over the refined transforms.
#include <spherenet/multiway/pose_graph.hpp>
#include <spherenet/registration/icp.hpp>

#include <vector>

namespace spherenet {

/// A scan as the refinement uses it: recentred (original = offset + point), downsampled to the ICP voxel, and
/// prepared for ICP once for all its edges.
struct RefinementScan {
  Eigen::Vector3d offset;
  Points points;
  IcpCloud icp;
};
RefinementScan refinement_scan(const PointsD& points, const IcpConfig& icp);

/// Re-registers each kept edge from T_anchor_scan[i]^-1 T_anchor_scan[j]. Where ICP converges within the
/// graph's consistency bounds (config.max_rotation_deg, config.max_translation_radii * radius at the overlap)
/// and the scans overlap (within `trust_distance`) over at least the area of one support patch (pi R^2), the
/// edge takes the ICP transform, the point-to-plane information of the overlap and refined = true; other
/// edges stay as they were. Only kept edges: ICP from the map's poses on a pair the pairwise stage could not
/// confirm slides along thin overlaps (on the bunny scans it put 20 of 45 scan pairs beyond 2 deg / 2 mm).
/// Returns the number of edges refined.
int refine_edges(const std::vector<RefinementScan>& scans, const GraphSolution& solution, std::vector<GraphEdge>& edges,
                 double radius, double trust_distance, const IcpConfig& icp, const PoseGraphConfig& config);

}  // namespace spherenet
