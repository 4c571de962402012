// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Cycles of scans check each other. The pairwise verdict withholds trust from many right edges whose
// confidence is high but whose evidence one pair cannot rule out (object scans overlap in a thin curved
// shell, whose inliers fail the spread minimum). Such an edge is kept where other edges confirm it: its
// transform closes a cycle with kept edges, or it joins two parts of the graph that a second, independent
// edge joins the same way (and no rival placement is half as well supported).
#include <spherenet/multiway/pose_graph.hpp>

#include <vector>

namespace spherenet {

/// Marks as Kept (corroborated = true) the untrusted converged edges with a confidence of at least
/// config.corroboration_confidence and at least config.corroboration_min_inliers inliers that cycles confirm, within
/// half the bounds of the consistency check (config.max_rotation_deg, config.max_translation_radii * radius):
///  - an edge inside a part (a connected component of the kept edges) that agrees with the part's poses;
///  - the edges joining two parts (a scan no kept edge touches is a part of its own) whose placements of one
///    part in the other agree, at least two of them and at least twice as many as any other placement has.
/// Parts are joined one at a time, the best supported first, until nothing changes. A negative
/// corroboration_confidence corroborates nothing. Returns the number of edges it kept.
int corroborate_edges(int num_scans, std::vector<GraphEdge>& edges, double radius, const PoseGraphConfig& config);

}  // namespace spherenet
