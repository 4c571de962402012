// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/keypoints.hpp>

#include <algorithm>
#include <numeric>
#include <random>

namespace spherenet {

std::vector<int> random_keypoint_indices(std::size_t num_points, int count, std::uint64_t seed) {
  std::vector<int> all(num_points);
  std::iota(all.begin(), all.end(), 0);
  if (count <= 0) return all;
  // Partial Fisher-Yates with our own uniform draw: std::uniform_int_distribution is not specified
  // identically across standard libraries, and results must be reproducible for a seed. Its i-th pick
  // depends only on the first i draws, so a draw of k is the prefix of every larger draw.
  const std::size_t picks = std::min(num_points, static_cast<std::size_t>(count));
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < picks; ++i) {
    const std::uint64_t range = num_points - i;
    const std::size_t j = i + static_cast<std::size_t>(rng() % range);
    std::swap(all[i], all[j]);
  }
  all.resize(picks);
  return all;
}

Points gather(const Points& points, const std::vector<int>& indices) {
  Points out;
  out.reserve(indices.size());
  for (int i : indices) out.push_back(points.at(static_cast<std::size_t>(i)));
  return out;
}

}  // namespace spherenet
