// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

#include <cstdint>
#include <vector>

namespace spherenet {

/// Seeded uniform random sampling without replacement of `count` indices out of `num_points`
/// (all indices, in order, if count >= num_points or count <= 0). Same seed -> same indices.
std::vector<int> random_keypoint_indices(std::size_t num_points, int count, std::uint64_t seed);

/// Convenience: the points at `indices`.
Points gather(const Points& points, const std::vector<int>& indices);

}  // namespace spherenet
