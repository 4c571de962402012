// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The information matrix of a pairwise transform from its inlier correspondences.
#include <spherenet/multiway/pose_graph.hpp>
#include <spherenet/types.hpp>

namespace spherenet {

/// A small error of T_i_j moves a point q of scan i's frame by w x q + v = [-[q]x  I] (w, v). Summed over the
/// inliers' target points q (in scan i's frame), sum J^T J / d^2 is the information of (w, v) under unit
/// noise of d = the trust distance per point: a pose whose inliers lie on one plane gets a singular
/// direction, as it should. `points_i` are the inliers' points in scan i's frame.
Matrix6d information_matrix(const PointsD& points_i, double trust_distance);

}  // namespace spherenet
