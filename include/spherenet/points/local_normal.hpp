// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The shape of a point set: its scatter about the mean, and from it the normal of a surface at a point from its
// neighbours in a CellIndex.
#include <spherenet/points/cell_index.hpp>

#include <cstddef>
#include <vector>

namespace spherenet {

/// sum (q - mean)(q - mean)^T over `points` (zero for none): its eigenvectors are the set's principal
/// directions, its eigenvalues / n their variances.
Eigen::Matrix3d scatter_matrix(const std::vector<Eigen::Vector3d>& points);

/// The set's principal standard deviations, ascending (zeros for fewer than 3 points).
Eigen::Vector3d principal_stds(const std::vector<Eigen::Vector3d>& points);

/// The unit normal (direction of least spread) of the points `ids` (positions in index.sorted(), with their
/// squared distances `d2` from the query, as CellIndex::ball gives them) within `radius`; false with fewer
/// than `min_points` of them.
bool fit_normal(const CellIndex& index, const std::vector<int>& ids, const std::vector<float>& d2, float radius,
                std::size_t min_points, Eigen::Vector3d& normal);

}  // namespace spherenet
