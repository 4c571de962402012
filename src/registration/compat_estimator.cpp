// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/compat_estimator.hpp>

#include <spherenet/util/threads.hpp>

#include "registration/compat_graph.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>

namespace spherenet {
namespace {

using detail::build_graph;
using detail::columns;
using detail::common_neighbours;
using detail::Coords;
using detail::distances_from;
using detail::Edge;
using detail::Graph;
using detail::kParallelMin;
using detail::pair_difference;
using detail::Verifier;
using detail::weighted_rigid_fit;

// Leading eigenvector of the soft compatibility S (non-negative, symmetric) by power iteration from
// all ones; sums in index order.
// Serial: one iteration is ~deg x N multiply-adds (~0.1 M at 1000 candidates), less than what an OpenMP
// barrier per iteration costs on a loaded machine.
std::vector<double> leading_eigenvector(const Graph& g, int iterations) {
  std::vector<double> v(static_cast<std::size_t>(g.n), 1.0), next(v.size());
  for (int it = 0; it < iterations; ++it) {
    for (int i = 0; i < g.n; ++i) {
      double sum = 0.0;
      for (const Edge& e : g.adj[static_cast<std::size_t>(i)]) sum += e.score * v[static_cast<std::size_t>(e.j)];
      next[static_cast<std::size_t>(i)] = sum;
    }
    double norm = 0.0;
    for (double x : next) norm += x * x;
    norm = std::sqrt(norm);
    if (!(norm > 0.0)) return next;  // no compatible pair at all: every score 0
    double change = 0.0;
    for (std::size_t i = 0; i < next.size(); ++i) {
      next[i] /= norm;
      change += (next[i] - v[i]) * (next[i] - v[i]);
    }
    v.swap(next);
    if (change < 1e-12) break;
  }
  return v;
}

// Non-maximum suppression in source space, then the best `max_seeds` by score (ties: lower index).
std::vector<int> pick_seeds(const Points& s, const std::vector<double>& score, float radius, int max_seeds,
                            int threads) {
  const int n = static_cast<int>(s.size());
  const Coords cs = columns(s);
  std::vector<char> is_max(static_cast<std::size_t>(n), 0);
#pragma omp parallel num_threads(threads) if (n >= kParallelMin)
  {
    Eigen::ArrayXf dist;
#pragma omp for schedule(dynamic, 16)
    for (int i = 0; i < n; ++i) {
      distances_from(cs, i, dist);
      bool best = true;
      const double si = score[static_cast<std::size_t>(i)];
      for (int j = 0; j < n && best; ++j) {
        if (j == i || !(dist(j) < radius)) continue;
        const double sj = score[static_cast<std::size_t>(j)];
        if (sj > si || (sj == si && j < i)) best = false;
      }
      is_max[static_cast<std::size_t>(i)] = best;
    }
  }
  std::vector<int> seeds;
  for (int i = 0; i < n; ++i)
    if (is_max[static_cast<std::size_t>(i)]) seeds.push_back(i);
  std::sort(seeds.begin(), seeds.end(), [&](int a, int b) {
    const double sa = score[static_cast<std::size_t>(a)], sb = score[static_cast<std::size_t>(b)];
    return sa != sb ? sa > sb : a < b;
  });
  if (static_cast<int>(seeds.size()) > max_seeds) seeds.resize(static_cast<std::size_t>(max_seeds));
  return seeds;
}

// The `keep` members of `pool` (seed excluded) with the largest `value`, ties by candidate index.
std::vector<int> top_by(std::vector<std::pair<int, int>> value_index, int keep) {
  std::sort(value_index.begin(), value_index.end(),
            [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
  if (static_cast<int>(value_index.size()) > keep) value_index.resize(static_cast<std::size_t>(std::max(keep, 0)));
  std::vector<int> out;
  out.reserve(value_index.size());
  for (const auto& [value, index] : value_index) out.push_back(index);
  return out;
}

// Local spectral weights of a consensus set: leading eigenvector of (S_local + I), max-normalised.
std::vector<double> local_weights(const Points& s, const Points& t, const std::vector<int>& set, float tau,
                                  int iterations) {
  const std::size_t m = set.size();
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
  const double inv_tau2 = 1.0 / (static_cast<double>(tau) * tau);
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = a + 1; b < m; ++b) {
      const double d = pair_difference(s, t, set[a], set[b]);
      const double v = d < tau ? 1.0 - d * d * inv_tau2 : 0.0;
      M(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = v;
      M(static_cast<Eigen::Index>(b), static_cast<Eigen::Index>(a)) = v;
    }
  Eigen::VectorXd v = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(m));
  for (int it = 0; it < iterations; ++it) {
    Eigen::VectorXd next = M * v;
    next /= next.norm();
    const double change = (next - v).squaredNorm();
    v = next;
    if (change < 1e-12) break;
  }
  const double top = v.maxCoeff();
  std::vector<double> w(m);
  for (std::size_t a = 0; a < m; ++a) w[a] = top > 0.0 ? v(static_cast<Eigen::Index>(a)) / top : 0.0;
  return w;
}

struct Hypothesis {
  bool valid = false;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  std::size_t inliers = 0;
};

// The seed's two-stage consensus set and its weighted fit (no verification).
bool seed_hypothesis(const Graph& g, const Points& s, const Points& t, int seed, float tau, double min_spread,
                     const CompatConfig& cfg, Eigen::Matrix4d& T) {
  // Stage 1: the seed's compatible candidates by global SC2 = number of candidates compatible with both.
  std::vector<std::pair<int, int>> sc2;
  sc2.reserve(g.adj[static_cast<std::size_t>(seed)].size());
  for (const Edge& e : g.adj[static_cast<std::size_t>(seed)]) sc2.emplace_back(common_neighbours(g, seed, e.j), e.j);
  std::vector<int> stage1 = top_by(std::move(sc2), cfg.k1 - 1);
  stage1.insert(stage1.begin(), seed);
  if (stage1.size() < 3) return false;
  // Stage 2: SC2 recomputed inside the stage-1 set (C restricted to it), seed row, best k2 - 1.
  std::vector<std::pair<int, int>> local;
  for (std::size_t b = 1; b < stage1.size(); ++b) {
    int common = 0;
    for (std::size_t c = 1; c < stage1.size(); ++c)
      if (c != b && g.compatible(seed, stage1[c]) && g.compatible(stage1[c], stage1[b])) ++common;
    local.emplace_back(common, stage1[b]);
  }
  std::vector<int> set = top_by(std::move(local), cfg.k2 - 1);
  set.insert(set.begin(), seed);
  const std::vector<double> w = local_weights(s, t, set, tau, cfg.power_iterations);
  std::vector<Eigen::Vector3d> a, b;
  for (int i : set) {
    a.push_back(s[static_cast<std::size_t>(i)].cast<double>());
    b.push_back(t[static_cast<std::size_t>(i)].cast<double>());
  }
  return weighted_rigid_fit(a, b, w, min_spread, T);
}

// Least-squares refit of T on the correspondences within `threshold` of it (|T s - t| < threshold in
// float, as PCL counts); false when fewer than 3 or degenerate.
bool refit_on_inliers(const Points& source, const Points& target, const Correspondences& list, const Eigen::Matrix4d& T,
                      float threshold, double min_spread, Eigen::Matrix4d& out) {
  const Eigen::Matrix4f Tf = T.cast<float>();
  const float t2 = threshold * threshold;
  std::vector<Eigen::Vector3d> a, b;
  for (const Correspondence& c : list) {
    const Point& p = source[static_cast<std::size_t>(c.source)];
    const Point& q = target[static_cast<std::size_t>(c.target)];
    if ((Tf.topLeftCorner<3, 3>() * p + Tf.topRightCorner<3, 1>() - q).squaredNorm() >= t2) continue;
    a.push_back(p.cast<double>());
    b.push_back(q.cast<double>());
  }
  return weighted_rigid_fit(a, b, std::vector<double>(a.size(), 1.0), min_spread, out);
}

}  // namespace

void check_compat_config(const CompatConfig& c, float threshold) {
  if (!(threshold > 0.f) || !std::isfinite(threshold))
    throw InputError("compat estimator: inlier threshold must be positive");
  if (c.max_candidates < 3 || c.k1 < 3 || c.k2 < 3 || !(c.compatibility_ratio > 0.f) || !(c.nms_radius_ratio >= 0.f) ||
      !(c.seed_ratio > 0.0 && c.seed_ratio <= 1.0) || c.power_iterations < 1 || !(c.min_spread_ratio >= 0.f) ||
      c.refine_rounds < 0 || c.keep_hypotheses < 0)
    throw InputError(
        "compat estimator: invalid configuration (max_candidates, k1, k2 >= 3; ratios > 0; seed_ratio in (0, 1])");
}

std::vector<int> registration_inliers(const Points& source, const Points& target,
                                      const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                      float threshold) {
  if (correspondences.empty()) return {};
  const PclQuiet quiet;
  return Verifier(source, target, correspondences).select(T, threshold);
}

CompatResult estimate_rigid_compat(const Points& source, const Points& target, const Correspondences& correspondences,
                                   float inlier_threshold, const CompatConfig& config, int num_threads) {
  return estimate_rigid_compat(source, target, correspondences, correspondences, inlier_threshold, config, num_threads);
}

CompatResult estimate_rigid_compat(const Points& source, const Points& target, const Correspondences& candidates,
                                   const Correspondences& correspondences, float inlier_threshold,
                                   const CompatConfig& config, int num_threads) {
  check_compat_config(config, inlier_threshold);
  CompatResult result;
  // 1. Candidates: the best by descriptor distance (ties in list order), or the list's first ones.
  Points s, t;
  if (!detail::prepare_candidates(source, target, candidates, correspondences, config.max_candidates,
                                  config.rank_by_distance, "compat estimator", s, t))
    return result;
  const PclQuiet quiet;
  const int threads = resolve_threads(num_threads);
  const int n = static_cast<int>(s.size());
  result.num_candidates = n;

  // 2.-3. Compatibility graph, spectral scores, seeds.
  const float tau = config.compatibility_ratio * inlier_threshold;
  const Graph graph = build_graph(s, t, tau, threads);
  const std::vector<double> score = leading_eigenvector(graph, config.power_iterations);
  const int max_seeds = std::max(1, static_cast<int>(std::ceil(config.seed_ratio * n)));
  const std::vector<int> seeds = pick_seeds(s, score, config.nms_radius_ratio * inlier_threshold, max_seeds, threads);
  result.num_seeds = static_cast<int>(seeds.size());

  // 4.-5. One hypothesis per seed, verified over all correspondences by PCL's count.
  const Verifier verifier(source, target, correspondences);
  const double min_spread = static_cast<double>(config.min_spread_ratio) * inlier_threshold;
  std::vector<Hypothesis> hyp(seeds.size());
#pragma omp parallel for num_threads(threads) schedule(dynamic, 4) if (n >= kParallelMin)
  for (int k = 0; k < static_cast<int>(seeds.size()); ++k) {
    Hypothesis& h = hyp[static_cast<std::size_t>(k)];
    h.valid = seed_hypothesis(graph, s, t, seeds[static_cast<std::size_t>(k)], tau, min_spread, config, h.T);
    if (!h.valid) continue;
    h.inliers = verifier.count(h.T, inlier_threshold);
    // Local optimisation: one least-squares refit on the hypothesis' own inliers (a consensus set with a
    // few outliers biases the weighted fit); kept only if PCL's count grows.
    if (config.local_refit && h.inliers >= 3) {
      Eigen::Matrix4d T_lo;
      if (refit_on_inliers(source, target, correspondences, h.T, inlier_threshold, min_spread, T_lo)) {
        const std::size_t count = verifier.count(T_lo, inlier_threshold);
        if (count > h.inliers) h.T = T_lo, h.inliers = count;
      }
    }
  }
  if (config.keep_hypotheses > 0) {
    PosePool pool(config.keep_hypotheses);
    for (const Hypothesis& h : hyp)  // seed order: deterministic for any thread count
      if (h.valid) pool.add(h.T, static_cast<int>(h.inliers), 1);
    result.hypotheses = pool.sorted();
  }
  const Hypothesis* best = nullptr;
  for (const Hypothesis& h : hyp) {
    if (!h.valid) continue;
    ++result.num_hypotheses;
    if (best == nullptr || h.inliers > best->inliers) best = &h;  // ties: the better-ranked seed
  }
  if (best == nullptr || best->inliers < 3) return result;
  result.best_seed_inliers = static_cast<int>(best->inliers);

  // 6. Least-squares refit on the inliers while the set grows (a degenerate inlier set keeps the fit).
  Eigen::Matrix4d T = best->T;
  std::vector<int> inliers = detail::refit_winner(verifier, source, target, correspondences, inlier_threshold,
                                                  min_spread, config.refine_rounds, T);
  if (inliers.size() < 3) return result;
  result.converged = true;
  result.T_target_source = T;
  result.inliers = std::move(inliers);
  return result;
}

}  // namespace spherenet
