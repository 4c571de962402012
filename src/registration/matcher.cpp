// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/matcher.hpp>
#include <spherenet/util/threads.hpp>

#include <flann/flann.hpp>
#include <omp.h>

#include <algorithm>

namespace spherenet {
namespace {

// Exact nearest neighbour (FLANN single kd-tree) of every query row among the data rows.
std::vector<int> nearest_rows(const DescriptorMatrix& data, const DescriptorMatrix& queries, int threads,
                              std::vector<float>* distances) {
  const std::size_t dim = static_cast<std::size_t>(data.cols());
  flann::Matrix<float> data_m(const_cast<float*>(data.data()), static_cast<std::size_t>(data.rows()), dim);
  flann::KDTreeSingleIndex<flann::L2<float>> index(data_m, flann::KDTreeSingleIndexParams(10));
  index.buildIndex();
  flann::Matrix<float> query_m(const_cast<float*>(queries.data()), static_cast<std::size_t>(queries.rows()), dim);
  std::vector<int> nn(static_cast<std::size_t>(queries.rows()));
  std::vector<float> d2(nn.size());
  flann::Matrix<int> nn_m(nn.data(), nn.size(), 1);
  flann::Matrix<float> d2_m(d2.data(), d2.size(), 1);
  flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED);
  params.cores = threads;
  index.knnSearch(query_m, nn_m, d2_m, 1, params);
  if (distances) {
    distances->resize(d2.size());
    std::transform(d2.begin(), d2.end(), distances->begin(), [](float v) { return std::sqrt(std::max(v, 0.f)); });
  }
  return nn;
}

}  // namespace

Correspondences match_descriptors(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                  const MatcherConfig& config, int num_threads) {
  if (source.cols() != target.cols())
    throw InputError("match_descriptors: descriptor sizes differ (" + std::to_string(source.cols()) + " vs " +
                     std::to_string(target.cols()) + ")");
  Correspondences out;
  if (source.rows() == 0 || target.rows() == 0) return out;
  const int threads = resolve_threads(num_threads);
  std::vector<float> dist;
  const std::vector<int> s2t = nearest_rows(target, source, threads, &dist);
  std::vector<int> t2s;
  if (config.mutual) t2s = nearest_rows(source, target, threads, nullptr);
  out.reserve(s2t.size());
  for (std::size_t s = 0; s < s2t.size(); ++s) {
    const int t = s2t[s];
    if (t < 0) continue;
    if (config.mutual && t2s[static_cast<std::size_t>(t)] != static_cast<int>(s)) continue;
    out.push_back({static_cast<int>(s), t, dist[s]});
  }
  return out;
}

}  // namespace spherenet
