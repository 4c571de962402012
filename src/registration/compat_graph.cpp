// SPDX-License-Identifier: BSD-3-Clause
#include "registration/compat_graph.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace spherenet::detail {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Eigen::VectorXf coefficients(const Eigen::Matrix4d& T) {
  Eigen::VectorXf c(16);
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) c(4 * r + k) = static_cast<float>(T(r, k));
  return c;
}

// The build targets baseline x86-64 (see CMakeLists.txt), whose popcount is a bit-trick sequence: use the
// POPCNT instruction where the CPU has it (the count is the same either way).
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

}  // namespace

Verifier::Verifier(const Points& source, const Points& target, const Correspondences& correspondences) {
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

std::size_t Verifier::count(const Eigen::Matrix4d& T, float threshold) const {
  return model_->countWithinDistance(coefficients(T), threshold);
}

std::vector<int> Verifier::select(const Eigen::Matrix4d& T, float threshold) const {
  pcl::Indices in;
  model_->selectWithinDistance(coefficients(T), threshold, in);
  return std::vector<int>(in.begin(), in.end());
}

int common_bits(const std::uint64_t* a, const std::uint64_t* b, int words) {
  if (kHavePopcnt) return common_words_popcnt(a, b, words);
  int s = 0;
  for (int w = 0; w < words; ++w) s += __builtin_popcountll(a[w] & b[w]);
  return s;
}

int common_neighbours(const Graph& g, int i, int j) { return common_bits(g.row(i), g.row(j), g.words); }

Coords columns(const Points& p) {
  Coords c(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i) c.row(static_cast<Eigen::Index>(i)) = p[i].transpose().array();
  return c;
}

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

namespace {

void check_indices(const Points& source, const Points& target, const Correspondences& list, const char* who) {
  for (const Correspondence& c : list)
    if (c.source < 0 || c.target < 0 || static_cast<std::size_t>(c.source) >= source.size() ||
        static_cast<std::size_t>(c.target) >= target.size())
      throw std::out_of_range(std::string(who) + ": correspondence index outside the keypoints");
}

}  // namespace

bool prepare_candidates(const Points& source, const Points& target, const Correspondences& candidates,
                        const Correspondences& correspondences, int max_candidates, bool rank_by_distance,
                        const char* who, Points& s, Points& t) {
  for (const Correspondences* list : {&candidates, &correspondences}) check_indices(source, target, *list, who);
  if (candidates.size() < 3 || correspondences.size() < 3) return false;
  std::vector<int> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  if (rank_by_distance)
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return candidates[static_cast<std::size_t>(a)].descriptor_distance <
             candidates[static_cast<std::size_t>(b)].descriptor_distance;
    });
  if (static_cast<int>(order.size()) > max_candidates) order.resize(static_cast<std::size_t>(max_candidates));
  s.clear();
  t.clear();
  for (int k : order) {
    s.push_back(source[static_cast<std::size_t>(candidates[static_cast<std::size_t>(k)].source)]);
    t.push_back(target[static_cast<std::size_t>(candidates[static_cast<std::size_t>(k)].target)]);
  }
  return true;
}

std::vector<int> refit_winner(const Verifier& verifier, const Points& source, const Points& target,
                              const Correspondences& correspondences, float threshold, double min_spread, int rounds,
                              Eigen::Matrix4d& T) {
  std::vector<int> inliers = verifier.select(T, threshold);
  for (int round = 0; round < rounds; ++round) {
    std::vector<Eigen::Vector3d> a, b;
    for (int i : inliers) {
      const Correspondence& c = correspondences[static_cast<std::size_t>(i)];
      a.push_back(source[static_cast<std::size_t>(c.source)].cast<double>());
      b.push_back(target[static_cast<std::size_t>(c.target)].cast<double>());
    }
    Eigen::Matrix4d T_fit;
    if (!weighted_rigid_fit(a, b, std::vector<double>(a.size(), 1.0), min_spread, T_fit)) break;
    std::vector<int> refit = verifier.select(T_fit, threshold);
    if (refit.size() < inliers.size()) break;
    const bool grew = refit.size() > inliers.size();
    T = T_fit;
    inliers.swap(refit);
    if (!grew) break;
  }
  return inliers;
}

}  // namespace spherenet::detail
