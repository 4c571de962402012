// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/compat_estimator.hpp>

#include <spherenet/util/threads.hpp>

#include "util/pcl_quiet.hpp"

#include <pcl/point_types.h>
#include <pcl/sample_consensus/sac_model_registration.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>

namespace spherenet {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Model = pcl::SampleConsensusModelRegistration<pcl::PointXYZ>;

// PCL's registration model over the whole correspondence list: row i of both clouds is correspondence i.
// Its countWithinDistance / selectWithinDistance are the verification count of every estimator.
class Verifier {
 public:
  Verifier(const Points& source, const Points& target, const Correspondences& correspondences) {
    Cloud::Ptr src(new Cloud), dst(new Cloud);
    src->reserve(correspondences.size());
    dst->reserve(correspondences.size());
    for (const Correspondence& c : correspondences) {
      pcl::PointXYZ ps, pd;
      ps.getVector3fMap() = source.at(static_cast<std::size_t>(c.source));
      pd.getVector3fMap() = target.at(static_cast<std::size_t>(c.target));
      src->push_back(ps);
      dst->push_back(pd);
    }
    pcl::Indices indices(correspondences.size());
    std::iota(indices.begin(), indices.end(), 0);
    model_.reset(new Model(src, indices, false));
    model_->setInputTarget(dst, indices);
  }

  static Eigen::VectorXf coefficients(const Eigen::Matrix4d& T) {
    Eigen::VectorXf c(16);
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) c(4 * r + k) = static_cast<float>(T(r, k));
    return c;
  }
  /// Thread-safe (PCL's count is const and only reads the clouds).
  std::size_t count(const Eigen::Matrix4d& T, float threshold) const {
    return model_->countWithinDistance(coefficients(T), threshold);
  }
  std::vector<int> select(const Eigen::Matrix4d& T, float threshold) const {
    pcl::Indices in;
    model_->selectWithinDistance(coefficients(T), threshold, in);
    return std::vector<int>(in.begin(), in.end());
  }

 private:
  std::shared_ptr<Model> model_;
};

// Below this many candidates the whole estimate takes a few ms and threads do not pay (on a loaded machine a
// parallel region can cost more than the work).
constexpr int kParallelMin = 1000;

// A neighbour in the compatibility graph: candidate index and soft score S_ij.
struct Edge {
  int j;
  float score;
};

// The candidates' compatibility graph: bit rows of C (for SC2 popcounts) and adjacency lists with S.
struct Graph {
  int n = 0;
  int words = 0;                       // 64-bit words per bit row
  std::vector<std::uint64_t> bits;     // n x words
  std::vector<std::vector<Edge>> adj;  // ascending j
  const std::uint64_t* row(int i) const { return bits.data() + static_cast<std::size_t>(i) * words; }
  bool compatible(int i, int j) const { return (row(i)[j >> 6] >> (j & 63)) & 1u; }
};

// Candidates compatible with both i and j (the SC2 entry of a compatible pair). The build targets baseline
// x86-64 (see CMakeLists.txt), whose popcount is a bit-trick sequence: use the POPCNT instruction where the
// CPU has it (the count is the same either way).
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
__attribute__((target("popcnt"))) int common_words_popcnt(const std::uint64_t* a, const std::uint64_t* b, int words) {
  int s = 0;
  for (int w = 0; w < words; ++w) s += __builtin_popcountll(a[w] & b[w]);
  return s;
}
const bool kHavePopcnt = __builtin_cpu_supports("popcnt");
#else
constexpr bool kHavePopcnt = false;
int common_words_popcnt(const std::uint64_t*, const std::uint64_t*, int) { return 0; }
#endif

int common_neighbours(const Graph& g, int i, int j) {
  const std::uint64_t* a = g.row(i);
  const std::uint64_t* b = g.row(j);
  if (kHavePopcnt) return common_words_popcnt(a, b, g.words);
  int s = 0;
  for (int w = 0; w < g.words; ++w) s += __builtin_popcountll(a[w] & b[w]);
  return s;
}

float pair_difference(const Points& s, const Points& t, int i, int j) {
  return std::abs((s[i] - s[j]).norm() - (t[i] - t[j]).norm());
}

// Coordinates as columns (x, y, z) for the row-wise distance computations.
using Coords = Eigen::Array<float, Eigen::Dynamic, 3>;
Coords columns(const Points& p) {
  Coords c(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i) c.row(static_cast<Eigen::Index>(i)) = p[i].transpose().array();
  return c;
}

// Distances from point i to every point (Eigen's packet sqrt; IEEE-exact, so the (i, j) and (j, i)
// entries are the same float).
void distances_from(const Coords& c, int i, Eigen::ArrayXf& out) {
  const Eigen::Index k = i;
  out = ((c.col(0) - c(k, 0)).square() + (c.col(1) - c(k, 1)).square() + (c.col(2) - c(k, 2)).square()).sqrt();
}

Graph build_graph(const Points& s, const Points& t, float tau, int threads) {
  Graph g;
  g.n = static_cast<int>(s.size());
  g.words = (g.n + 63) / 64;
  g.bits.assign(static_cast<std::size_t>(g.n) * g.words, 0u);
  g.adj.resize(static_cast<std::size_t>(g.n));
  const float inv_tau2 = 1.f / (tau * tau);
  const Coords cs = columns(s), ct = columns(t);
  // Each row is written by one thread; the pair difference is symmetric, so the graph is too.
#pragma omp parallel num_threads(threads) if (g.n >= kParallelMin)
  {
    Eigen::ArrayXf ds, dt, d;
#pragma omp for schedule(dynamic, 16)
    for (int i = 0; i < g.n; ++i) {
      distances_from(cs, i, ds);
      distances_from(ct, i, dt);
      d = (ds - dt).abs();
      std::uint64_t* bits = g.bits.data() + static_cast<std::size_t>(i) * g.words;
      std::vector<Edge>& adj = g.adj[static_cast<std::size_t>(i)];
      for (int j = 0; j < g.n; ++j) {
        const float dij = d(j);
        if (j == i || !(dij < tau)) continue;
        bits[j >> 6] |= std::uint64_t{1} << (j & 63);
        adj.push_back({j, 1.f - dij * dij * inv_tau2});
      }
    }
  }
  return g;
}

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

// Weighted least-squares rigid motion a -> b (Kabsch/Umeyama without scale) in double. False when fewer
// than 3 weighted points or when the weighted source points are (nearly) collinear: their second
// principal standard deviation below `min_spread`, where the rotation about the line is not fixed.
bool weighted_rigid_fit(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                        const std::vector<double>& w, double min_spread, Eigen::Matrix4d& T) {
  double total = 0.0;
  int positive = 0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!(w[i] > 0.0)) continue;
    total += w[i];
    ca += w[i] * a[i];
    cb += w[i] * b[i];
    ++positive;
  }
  if (positive < 3 || !(total > 0.0)) return false;
  ca /= total;
  cb /= total;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero(), H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!(w[i] > 0.0)) continue;
    const Eigen::Vector3d da = a[i] - ca, db = b[i] - cb;
    cov += w[i] * da * da.transpose();
    H += w[i] * da * db.transpose();
  }
  cov /= total;
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(std::sqrt(std::max(0.0, ev(1))) >= min_spread)) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0) D(2, 2) = -1.0;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = cb - R * ca;
  return T.allFinite();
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
  for (const Correspondences* list : {&candidates, &correspondences})
    for (const Correspondence& c : *list)
      if (c.source < 0 || c.target < 0 || static_cast<std::size_t>(c.source) >= source.size() ||
          static_cast<std::size_t>(c.target) >= target.size())
        throw std::out_of_range("compat estimator: correspondence index outside the keypoints");
  if (candidates.size() < 3 || correspondences.size() < 3) return result;
  const PclQuiet quiet;
  const int threads = resolve_threads(num_threads);

  // 1. Candidates: the best by descriptor distance (ties in list order), or the list's first ones.
  std::vector<int> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  if (config.rank_by_distance)
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return candidates[static_cast<std::size_t>(a)].descriptor_distance <
             candidates[static_cast<std::size_t>(b)].descriptor_distance;
    });
  if (static_cast<int>(order.size()) > config.max_candidates)
    order.resize(static_cast<std::size_t>(config.max_candidates));
  Points s, t;
  for (int k : order) {
    s.push_back(source[static_cast<std::size_t>(candidates[static_cast<std::size_t>(k)].source)]);
    t.push_back(target[static_cast<std::size_t>(candidates[static_cast<std::size_t>(k)].target)]);
  }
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
  std::vector<int> inliers = verifier.select(T, inlier_threshold);
  for (int round = 0; round < config.refine_rounds; ++round) {
    std::vector<Eigen::Vector3d> a, b;
    for (int i : inliers) {
      const Correspondence& c = correspondences[static_cast<std::size_t>(i)];
      a.push_back(source[static_cast<std::size_t>(c.source)].cast<double>());
      b.push_back(target[static_cast<std::size_t>(c.target)].cast<double>());
    }
    Eigen::Matrix4d T_fit;
    if (!weighted_rigid_fit(a, b, std::vector<double>(a.size(), 1.0), min_spread, T_fit)) break;
    std::vector<int> refit = verifier.select(T_fit, inlier_threshold);
    if (refit.size() < inliers.size()) break;
    const bool grew = refit.size() > inliers.size();
    T = T_fit;
    inliers.swap(refit);
    if (!grew) break;
  }
  if (inliers.size() < 3) return result;
  result.converged = true;
  result.T_target_source = T;
  result.inliers = std::move(inliers);
  return result;
}

}  // namespace spherenet
