// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/keypoints.hpp>

#include <numeric>
#include <random>

namespace spherenet {

std::vector<int> random_keypoint_indices(std::size_t num_points, int count, std::uint64_t seed) {
  std::vector<int> all(num_points);
  std::iota(all.begin(), all.end(), 0);
  if (count <= 0 || static_cast<std::size_t>(count) >= num_points) return all;
  // Partial Fisher-Yates with our own uniform draw: std::uniform_int_distribution is not specified
  // identically across standard libraries, and results must be reproducible for a seed.
  std::mt19937_64 rng(seed);
  for (int i = 0; i < count; ++i) {
    const std::uint64_t range = num_points - static_cast<std::size_t>(i);
    const std::size_t j = i + static_cast<std::size_t>(rng() % range);
    std::swap(all[i], all[j]);
  }
  all.resize(count);
  return all;
}

Points gather(const Points& points, const std::vector<int>& indices) {
  Points out;
  out.reserve(indices.size());
  for (int i : indices) out.push_back(points.at(static_cast<std::size_t>(i)));
  return out;
}

}  // namespace spherenet
