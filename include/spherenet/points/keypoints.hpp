// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

#include <cstdint>
#include <vector>

namespace spherenet {

/// Seeded uniform random sampling without replacement of min(count, num_points) indices out of
/// `num_points`, in random order (all indices in order if count <= 0). Same seed -> same indices, and
/// prefix-stable: the first k indices of a draw are the draw of k (so keypoints can be added later).
std::vector<int> random_keypoint_indices(std::size_t num_points, int count, std::uint64_t seed);

/// Convenience: the points at `indices`.
Points gather(const Points& points, const std::vector<int>& indices);

}  // namespace spherenet
