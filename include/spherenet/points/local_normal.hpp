// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The normal of a surface at a point from its neighbours in a CellIndex.
#include <spherenet/points/cell_index.hpp>

#include <cstddef>
#include <vector>

namespace spherenet {

/// The unit normal (direction of least spread) of the points `ids` (positions in index.sorted(), with their
/// squared distances `d2` from the query, as CellIndex::ball gives them) within `radius`; false with fewer
/// than `min_points` of them.
bool fit_normal(const CellIndex& index, const std::vector<int>& ids, const std::vector<float>& d2, float radius,
                std::size_t min_points, Eigen::Vector3d& normal);

}  // namespace spherenet
