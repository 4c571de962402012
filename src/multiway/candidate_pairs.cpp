// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/candidate_pairs.hpp>

#include <algorithm>
#include <numeric>
#include <set>

namespace spherenet {
namespace {

void normalise(Eigen::Ref<Eigen::VectorXf> v) {
  const float n = v.norm();
  if (n > 0.f) v /= n;
}

// The M scans most similar to scan i (cosine of the global descriptors), beyond the sequential window.
std::vector<int> nearest_scans(const std::vector<Eigen::VectorXf>& globals, int i, const PairingConfig& config) {
  std::vector<int> others;
  for (int j = 0; j < static_cast<int>(globals.size()); ++j)
    if (std::abs(j - i) > config.sequential_window) others.push_back(j);
  std::vector<float> similarity(globals.size(), 0.f);
  for (int j : others) similarity[j] = globals[i].dot(globals[j]);
  const auto more_similar = [&](int a, int b) {
    return similarity[a] > similarity[b] || (similarity[a] == similarity[b] && a < b);
  };
  const std::size_t m = std::min<std::size_t>(others.size(), std::max(0, config.loop_candidates));
  std::partial_sort(others.begin(), others.begin() + static_cast<std::ptrdiff_t>(m), others.end(), more_similar);
  others.resize(m);
  return others;
}

}  // namespace

Eigen::VectorXf global_descriptor(const DescriptorMatrix& descriptors) {
  const Eigen::Index d = descriptors.cols();
  Eigen::VectorXf g = Eigen::VectorXf::Zero(2 * d);
  if (descriptors.rows() == 0) return g;
  // Mean pooling says what the scan is mostly made of; max pooling keeps rare, distinctive structure.
  g.head(d) = descriptors.colwise().mean().transpose();
  g.tail(d) = descriptors.colwise().maxCoeff().transpose();
  normalise(g.head(d));
  normalise(g.tail(d));
  normalise(g);
  return g;
}

std::vector<std::pair<int, int>> candidate_pairs(const std::vector<Eigen::VectorXf>& globals,
                                                 const PairingConfig& config) {
  const int n = static_cast<int>(globals.size());
  std::set<std::pair<int, int>> pairs;
  const bool all = n <= config.all_pairs_max_scans;
  for (int i = 0; i < n; ++i) {
    const int last = all ? n - 1 : std::min(n - 1, i + config.sequential_window);
    for (int j = i + 1; j <= last; ++j) pairs.emplace(i, j);
    if (all) continue;
    for (int j : nearest_scans(globals, i, config)) pairs.emplace(std::min(i, j), std::max(i, j));
  }
  return {pairs.begin(), pairs.end()};
}

}  // namespace spherenet
