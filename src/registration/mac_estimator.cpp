// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/mac_estimator.hpp>

#include <spherenet/util/timer.hpp>
#include <spherenet/util/threads.hpp>

#include "registration/compat_graph.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <numeric>
#include <tuple>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace spherenet {
namespace {

using detail::Graph;

// The clique graph in search order: vertex v here is candidate label[v] (decreasing degree), bit rows of
// its neighbours and the dense second-order edge weights.
struct CliqueGraph {
  int n = 0;
  int words = 0;
  std::vector<int> label;           // search vertex -> candidate index
  std::vector<std::uint64_t> bits;  // n x words
  std::vector<std::int32_t> w;      // n x n fixed-point weights (kWeightScale), 0 off the edges
  long edges = 0;
  const std::uint64_t* row(int v) const { return bits.data() + static_cast<std::size_t>(v) * words; }
  std::int64_t weight(int a, int b) const { return w[static_cast<std::size_t>(a) * n + b]; }
};

// Edge weights in fixed point: integer sums are exact, so a clique's weight does not depend on the order its
// members were found in and can be summed incrementally along the search path (w <= max_candidates, so a
// weight fits 31 bits and a clique of up to 20000 members 63).
constexpr float kWeightScale = 65536.f;

CliqueGraph clique_graph(const Graph& g, int min_common, int threads) {
  const int n = g.n;
  // Second-order weights and the kept edges, per candidate row (each row written by one thread).
  std::vector<std::vector<std::pair<int, float>>> keep(static_cast<std::size_t>(n));
#pragma omp parallel for num_threads(threads) schedule(dynamic, 16) if (n >= detail::kParallelMin)
  for (int i = 0; i < n; ++i)
    for (const detail::Edge& e : g.adj[static_cast<std::size_t>(i)]) {
      const int common = detail::common_neighbours(g, i, e.j);
      if (common < min_common) continue;
      keep[static_cast<std::size_t>(i)].emplace_back(e.j, e.score * static_cast<float>(common));
    }
  CliqueGraph c;
  c.n = n;
  c.words = (n + 63) / 64;
  c.label.resize(static_cast<std::size_t>(n));
  std::iota(c.label.begin(), c.label.end(), 0);
  std::stable_sort(c.label.begin(), c.label.end(), [&](int a, int b) {
    return keep[static_cast<std::size_t>(a)].size() > keep[static_cast<std::size_t>(b)].size();
  });
  std::vector<int> vertex(static_cast<std::size_t>(n));
  for (int v = 0; v < n; ++v) vertex[static_cast<std::size_t>(c.label[static_cast<std::size_t>(v)])] = v;
  c.bits.assign(static_cast<std::size_t>(n) * c.words, 0u);
  c.w.assign(static_cast<std::size_t>(n) * n, 0);
  for (int i = 0; i < n; ++i) {
    const int a = vertex[static_cast<std::size_t>(i)];
    for (const auto& [j, weight] : keep[static_cast<std::size_t>(i)]) {
      const int b = vertex[static_cast<std::size_t>(j)];
      c.bits[static_cast<std::size_t>(a) * c.words + (b >> 6)] |= std::uint64_t{1} << (b & 63);
      c.w[static_cast<std::size_t>(a) * n + b] = static_cast<std::int32_t>(std::lround(weight * kWeightScale));
      ++c.edges;
    }
  }
  c.edges /= 2;
  return c;
}

// Degeneracy order: repeatedly remove a vertex of least remaining degree (ties: the lower vertex).
std::vector<int> degeneracy_order(const CliqueGraph& c) {
  const int n = c.n;
  std::vector<int> degree(static_cast<std::size_t>(n));
  for (int v = 0; v < n; ++v) {
    int d = 0;
    for (int k = 0; k < c.words; ++k) d += __builtin_popcountll(c.row(v)[k]);
    degree[static_cast<std::size_t>(v)] = d;
  }
  // Bucket queue by degree; within a bucket the lowest vertex first (std::set-free: scan from the lowest
  // non-empty bucket, buckets kept as sorted vectors would cost more than this at n <= a few thousand).
  std::vector<char> removed(static_cast<std::size_t>(n), 0);
  std::vector<int> order;
  order.reserve(static_cast<std::size_t>(n));
  for (int step = 0; step < n; ++step) {
    int best = -1;
    for (int v = 0; v < n; ++v)
      if (!removed[static_cast<std::size_t>(v)] &&
          (best < 0 || degree[static_cast<std::size_t>(v)] < degree[static_cast<std::size_t>(best)]))
        best = v;
    removed[static_cast<std::size_t>(best)] = 1;
    order.push_back(best);
    const std::uint64_t* r = c.row(best);
    for (int k = 0; k < c.words; ++k)
      for (std::uint64_t m = r[k]; m; m &= m - 1) {
        const int u = 64 * k + __builtin_ctzll(m);
        if (!removed[static_cast<std::size_t>(u)]) --degree[static_cast<std::size_t>(u)];
      }
  }
  return order;
}

// A clique and the key that orders it: heavier first, then the outer position and the order found.
struct Clique {
  std::int64_t weight = 0;  // fixed point (kWeightScale): the sum over the clique's edges
  int outer = 0;
  int seq = 0;
  std::vector<int> members;  // search vertices, ascending
};
bool heavier(const Clique& a, const Clique& b) {
  if (a.weight != b.weight) return a.weight > b.weight;
  return std::tie(a.outer, a.seq) < std::tie(b.outer, b.seq);
}

// One thread's node-guided selection: per vertex, the heaviest clique seen that contains it.
struct Selection {
  std::vector<Clique> store;  // every clique that was the best of some vertex when found
  std::vector<int> best;      // vertex -> index into store, -1 none
  long cliques = 0;
  int truncated = 0;
  explicit Selection(int n) : best(static_cast<std::size_t>(n), -1) {}
  // `members` in the order found; a kept clique stores them ascending.
  void offer(std::int64_t weight, int outer, int seq, const std::vector<int>& members) {
    ++cliques;
    const int index = static_cast<int>(store.size());
    bool kept = false;
    for (int v : members) {
      int& b = best[static_cast<std::size_t>(v)];
      if (b < 0 || outweighs(weight, outer, seq, store[static_cast<std::size_t>(b)])) {
        b = index;
        kept = true;
      }
    }
    if (!kept) return;
    Clique c;
    c.weight = weight;
    c.outer = outer;
    c.seq = seq;
    c.members = members;
    std::sort(c.members.begin(), c.members.end());
    store.push_back(std::move(c));
  }

 private:
  static bool outweighs(std::int64_t weight, int outer, int seq, const Clique& b) {
    if (weight != b.weight) return weight > b.weight;
    return std::tie(outer, seq) < std::tie(b.outer, b.seq);
  }
};

// Bron-Kerbosch with pivoting below one outer vertex, at most `budget` calls.
class Search {
 public:
  Search(const CliqueGraph& c, int min_size, long budget, long work_budget, Selection& sel)
      : c_(c), min_size_(min_size), budget_(budget), work_budget_(work_budget > 0 ? work_budget : -1), sel_(sel) {}

  // Maximal cliques containing `v` whose other members are in P (later neighbours), none in X (earlier).
  void run(int outer, int v, const std::vector<std::uint64_t>& P, const std::vector<std::uint64_t>& X) {
    outer_ = outer;
    seq_ = 0;
    calls_ = 0;
    work_ = 0;
    truncated_ = false;
    R_.assign(1, v);
    weight_.assign(1, 0);
    level(0).assign(P.begin(), P.end());
    level(0).insert(level(0).end(), X.begin(), X.end());
    expand(0);
    if (truncated_) ++sel_.truncated;
  }

 private:
  // Level d holds P (words) then X (words); the next level's sets are written into level(d + 1).
  std::vector<std::uint64_t>& level(int d) {
    while (static_cast<int>(levels_.size()) <= d) levels_.emplace_back(2 * static_cast<std::size_t>(c_.words));
    return levels_[static_cast<std::size_t>(d)];
  }

  // The work bound's end of a search: no more branches, the current path is completed greedily (always the
  // lowest vertex of P, i.e. the best-connected one) to a leaf, reported if maximal. So a search stopped
  // deep inside one large clique (a clean inlier set) still reports it; costs words per added vertex.
  void finish(int d) {
    const int words = c_.words;
    std::vector<std::uint64_t>& path = level(d + 1);
    const std::uint64_t* from = level(d).data();
    std::copy(from, from + 2 * static_cast<std::ptrdiff_t>(words), path.begin());
    std::uint64_t* P = path.data();
    std::uint64_t* X = P + words;
    const std::size_t depth = R_.size();
    for (;;) {
      int v = -1;
      for (int k = 0; k < words && v < 0; ++k)
        if (P[k] != 0) v = 64 * k + __builtin_ctzll(P[k]);
      if (v < 0) break;
      const std::uint64_t* Nv = c_.row(v);
      for (int k = 0; k < words; ++k) {
        P[k] &= Nv[k];
        X[k] &= Nv[k];
      }
      push(v);
    }
    bool maximal = true;
    for (int k = 0; k < words && maximal; ++k) maximal = X[k] == 0;
    if (maximal && static_cast<int>(R_.size()) >= min_size_) report();
    R_.resize(depth);
    weight_.resize(depth);
  }

  // R's weight is kept along the path (weight_.back()), so a maximal clique costs O(|R|) to offer.
  void report() { sel_.offer(weight_.back(), outer_, seq_++, R_); }

  // Adds v to R, its weight to R's (the edges from v to every member).
  void push(int v) {
    std::int64_t added = 0;
    for (int u : R_) added += c_.weight(u, v);
    weight_.push_back(weight_.back() + added);
    R_.push_back(v);
  }

  void expand(int d) {
    if (++calls_ > budget_) {
      truncated_ = true;
      return;
    }
    const int words = c_.words;
    std::uint64_t* P = level(d).data();
    std::uint64_t* X = P + words;
    int p_count = 0, x_count = 0;
    for (int k = 0; k < words; ++k) p_count += __builtin_popcountll(P[k]), x_count += __builtin_popcountll(X[k]);
    if (p_count == 0) {
      if (x_count == 0 && static_cast<int>(R_.size()) >= min_size_) report();
      return;
    }
    if (static_cast<int>(R_.size()) + p_count < min_size_) return;  // no clique of the reported size below
    if (work_budget_ > 0 && work_ > work_budget_) {
      truncated_ = true;
      finish(d);
      return;
    }
    // Pivot: the vertex of P u X with the most neighbours in P (ties: the lower vertex). Only P's span of
    // words can hold common bits, and no vertex has more than |P| neighbours in P (a later one would not
    // replace it), so both shortcuts pick the same pivot as the full scan.
    int lo = 0, hi = words - 1;
    while (P[lo] == 0) ++lo;
    while (P[hi] == 0) --hi;
    const int span = hi - lo + 1;
    int pivot = -1, pivot_count = -1;
    for (int k = 0; k < words && pivot_count < p_count; ++k)
      for (std::uint64_t m = P[k] | X[k]; m; m &= m - 1) {
        const int u = 64 * k + __builtin_ctzll(m);
        const int cnt = detail::common_bits(P + lo, c_.row(u) + lo, span);
        work_ += span;
        if (cnt > pivot_count) pivot = u, pivot_count = cnt;
        if (pivot_count == p_count) break;
      }
    const std::uint64_t* Nu = c_.row(pivot);
    std::vector<int> branch;
    for (int k = 0; k < words; ++k)
      for (std::uint64_t m = P[k] & ~Nu[k]; m; m &= m - 1) branch.push_back(64 * k + __builtin_ctzll(m));
    for (int v : branch) {
      if (truncated_) return;
      const std::uint64_t* Nv = c_.row(v);
      std::vector<std::uint64_t>& next = level(d + 1);
      P = level(d).data();  // level() may have reallocated the outer vector (not the rows)
      X = P + words;
      for (int k = 0; k < words; ++k) {
        next[static_cast<std::size_t>(k)] = P[k] & Nv[k];
        next[static_cast<std::size_t>(words) + static_cast<std::size_t>(k)] = X[k] & Nv[k];
      }
      push(v);
      expand(d + 1);
      R_.pop_back();
      weight_.pop_back();
      P = level(d).data();
      X = P + words;
      P[v >> 6] &= ~(std::uint64_t{1} << (v & 63));
      X[v >> 6] |= std::uint64_t{1} << (v & 63);
    }
  }

  const CliqueGraph& c_;
  int min_size_;
  long budget_;
  long work_budget_;  // -1: no bound
  Selection& sel_;
  std::vector<std::vector<std::uint64_t>> levels_;
  std::vector<int> R_;
  std::vector<std::int64_t> weight_;  // weight_[k]: the weight of R_'s first k + 1 members
  int outer_ = 0, seq_ = 0;
  long calls_ = 0;
  long work_ = 0;  // 64-bit words the pivot scans compared below this outer vertex
  bool truncated_ = false;
};

struct Hypothesis {
  bool valid = false;
  bool screened_out = false;  // below the prescreen share: never counted over the verification list
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  std::size_t inliers = 0;
};

// Steps 3-4: the maximal cliques below each outer vertex (degeneracy order, in parallel), each candidate's
// heaviest clique, merged over the threads; the distinct kept cliques, heaviest first.
struct Selected {
  std::vector<Selection> selections;  // owns the cliques `chosen` points to
  std::vector<const Clique*> chosen;
};

void search_cliques(const CliqueGraph& cg, const MacConfig& config, int teams, bool parallel,
                    std::vector<Selection>& selections) {
  const int n = cg.n;
  const std::vector<int> order = degeneracy_order(cg);
  std::vector<int> position(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) position[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])] = k;
#pragma omp parallel num_threads(teams) if (parallel)
  {
#ifdef _OPENMP
    Selection& sel = selections[static_cast<std::size_t>(omp_get_thread_num())];
#else
    Selection& sel = selections[0];
#endif
    Search search(cg, config.min_clique_size, config.max_calls_per_node, config.max_work_per_node, sel);
    std::vector<std::uint64_t> P(static_cast<std::size_t>(cg.words)), X(static_cast<std::size_t>(cg.words));
#pragma omp for schedule(dynamic, 8)
    for (int k = 0; k < n; ++k) {
      const int v = order[static_cast<std::size_t>(k)];
      std::fill(P.begin(), P.end(), 0u);
      std::fill(X.begin(), X.end(), 0u);
      const std::uint64_t* r = cg.row(v);
      for (int w = 0; w < cg.words; ++w)
        for (std::uint64_t m = r[w]; m; m &= m - 1) {
          const int u = 64 * w + __builtin_ctzll(m);
          (position[static_cast<std::size_t>(u)] > k ? P : X)[static_cast<std::size_t>(u >> 6)] |= std::uint64_t{1}
                                                                                                   << (u & 63);
        }
      search.run(k, v, P, X);
    }
  }
}

Selected select_cliques(const CliqueGraph& cg, const MacConfig& config, int teams, bool parallel, MacResult& result) {
  const int n = cg.n;
  Selected out;
  out.selections.assign(static_cast<std::size_t>(teams), Selection(n));
  search_cliques(cg, config, teams, parallel, out.selections);
  // Per vertex the heaviest clique over all threads (the key is a total order), then the distinct ones.
  for (int v = 0; v < n; ++v) {
    const Clique* best = nullptr;
    for (const Selection& sel : out.selections) {
      const int b = sel.best[static_cast<std::size_t>(v)];
      if (b >= 0 && (best == nullptr || heavier(sel.store[static_cast<std::size_t>(b)], *best)))
        best = &sel.store[static_cast<std::size_t>(b)];
    }
    if (best != nullptr) out.chosen.push_back(best);
  }
  for (const Selection& sel : out.selections) {
    result.num_cliques += sel.cliques;
    result.truncated_nodes += sel.truncated;
  }
  std::vector<const Clique*>& chosen = out.chosen;
  std::sort(chosen.begin(), chosen.end(), [](const Clique* a, const Clique* b) { return heavier(*a, *b); });
  chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());  // the same clique: the same object
  result.num_selected = static_cast<int>(chosen.size());
  if (static_cast<int>(chosen.size()) > config.max_hypotheses)
    chosen.resize(static_cast<std::size_t>(config.max_hypotheses));
  return out;
}

// Step 4: a weighted fit per clique (node weight = its edge weights inside the clique), counted by `counter`.
std::vector<Hypothesis> fit_cliques(const std::vector<const Clique*>& chosen, const CliqueGraph& cg, const Points& s,
                                    const Points& t, double min_spread, const detail::Verifier& counter,
                                    float threshold, int threads, bool parallel) {
  std::vector<Hypothesis> hyp(chosen.size());
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8) if (parallel)
  for (int k = 0; k < static_cast<int>(chosen.size()); ++k) {
    const std::vector<int>& members = chosen[static_cast<std::size_t>(k)]->members;
    std::vector<Eigen::Vector3d> a, b;
    std::vector<double> w;
    for (int v : members) {
      std::int64_t sum = 0;
      for (int u : members) sum += cg.weight(v, u);
      const std::size_t i = static_cast<std::size_t>(cg.label[static_cast<std::size_t>(v)]);
      a.push_back(s[i].cast<double>());
      b.push_back(t[i].cast<double>());
      w.push_back(static_cast<double>(sum) / kWeightScale);
    }
    Hypothesis& h = hyp[static_cast<std::size_t>(k)];
    h.valid = detail::weighted_rigid_fit(a, b, w, min_spread, h.T);
    if (h.valid) h.inliers = counter.count(h.T, threshold);
  }
  return hyp;
}

// Step 5 with a separate verification list: the fits with at least prescreen_share of the best count over the
// graph's own list, and of those at most max_verified, are counted over the verification list; returns how many.
int prescreen_and_verify(std::vector<Hypothesis>& hyp, const MacConfig& config, const detail::Verifier& verifier,
                         float threshold, int threads, bool parallel) {
  std::size_t most = 0;
  for (const Hypothesis& h : hyp)
    if (h.valid) most = std::max(most, h.inliers);
  const double floor = static_cast<double>(config.prescreen_share) * static_cast<double>(most);
  std::vector<int> kept;
  for (int k = 0; k < static_cast<int>(hyp.size()); ++k) {
    Hypothesis& h = hyp[static_cast<std::size_t>(k)];
    if (!h.valid) continue;
    if (static_cast<double>(h.inliers) >= floor)
      kept.push_back(k);
    else
      h.screened_out = true;
  }
  if (config.max_verified > 0 && static_cast<int>(kept.size()) > config.max_verified) {
    // Dense graphs (high-overlap pairs) pass hundreds of near-identical fits: only the strongest by the
    // first count go on to the long list (ties: the heavier clique, the earlier index).
    std::stable_sort(kept.begin(), kept.end(), [&](int a, int b) {
      return hyp[static_cast<std::size_t>(a)].inliers > hyp[static_cast<std::size_t>(b)].inliers;
    });
    for (std::size_t q = static_cast<std::size_t>(config.max_verified); q < kept.size(); ++q)
      hyp[static_cast<std::size_t>(kept[q])].screened_out = true;
    kept.resize(static_cast<std::size_t>(config.max_verified));
    std::sort(kept.begin(), kept.end());
  }
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8) if (parallel)
  for (int q = 0; q < static_cast<int>(kept.size()); ++q) {
    Hypothesis& h = hyp[static_cast<std::size_t>(kept[static_cast<std::size_t>(q)])];
    h.inliers = verifier.count(h.T, threshold);
  }
  return static_cast<int>(kept.size());
}

// The winner: most inliers among the fits still in (ties: the heavier clique, listed first); -1 for none.
int best_hypothesis(const std::vector<Hypothesis>& hyp, bool prescreened, MacResult& result) {
  int best = -1;
  for (int k = 0; k < static_cast<int>(hyp.size()); ++k) {
    const Hypothesis& h = hyp[static_cast<std::size_t>(k)];
    if (!h.valid) continue;
    ++result.num_hypotheses;
    if (!prescreened) ++result.num_verified;
    if (h.screened_out) continue;
    if (best < 0 || h.inliers > hyp[static_cast<std::size_t>(best)].inliers) best = k;
  }
  return best;
}

std::vector<PoseCandidate> distinct_hypotheses(const std::vector<Hypothesis>& hyp, int keep) {
  if (keep <= 0) return {};
  PosePool pool(keep);
  for (const Hypothesis& h : hyp)  // heaviest clique first: deterministic for any thread count
    if (h.valid && !h.screened_out) pool.add(h.T, static_cast<int>(h.inliers));
  return pool.sorted();
}

}  // namespace

void check_mac_config(const MacConfig& c, float threshold) {
  if (!(threshold > 0.f) || !std::isfinite(threshold))
    throw InputError("mac estimator: inlier threshold must be positive");
  if (c.max_candidates < 3 || !(c.compatibility_ratio > 0.f) || !std::isfinite(c.compatibility_ratio) ||
      c.min_common < 0 || c.min_clique_size < 3 || c.max_calls_per_node < 1 || c.max_work_per_node < 0 ||
      c.max_hypotheses < 1 || !(c.min_spread_ratio >= 0.f) || c.refine_rounds < 0 || c.keep_hypotheses < 0 ||
      c.max_verified < 0 || !(c.prescreen_share >= 0.f) || !(c.prescreen_share <= 1.f))
    throw InputError(
        "mac estimator: invalid configuration (max_candidates, min_clique_size >= 3; ratio > 0; min_common >= 0; "
        "call and hypothesis caps >= 1; work bound, verified cap >= 0; prescreen share in [0, 1])");
}

MacResult estimate_rigid_mac(const Points& source, const Points& target, const Correspondences& correspondences,
                             float inlier_threshold, const MacConfig& config, int num_threads) {
  return estimate_rigid_mac(source, target, correspondences, correspondences, inlier_threshold, config, num_threads);
}

MacResult estimate_rigid_mac(const Points& source, const Points& target, const Correspondences& candidates,
                             const Correspondences& correspondences, float inlier_threshold, const MacConfig& config,
                             int num_threads) {
  check_mac_config(config, inlier_threshold);
  MacResult result;
  // 1.-2. The capped candidates and their compatibility graph, then the second-order clique graph.
  Points s, t;
  if (!detail::prepare_candidates(source, target, candidates, correspondences, config.max_candidates, true,
                                  "mac estimator", s, t))
    return result;
  const PclQuiet quiet;
  const int threads = resolve_threads(num_threads);
  const int n = static_cast<int>(s.size());
  result.num_candidates = n;
  const float tau = config.compatibility_ratio * inlier_threshold;
  const CliqueGraph cg = clique_graph(detail::build_graph(s, t, tau, threads), config.min_common, threads);
  result.num_edges = cg.edges;
  const bool parallel = n >= detail::kParallelMin && threads > 1;
  const Selected selected = select_cliques(cg, config, parallel ? threads : 1, parallel, result);

  // 4.-5. Fits verified over the verification list by PCL's count (prescreened over the graph's own list when
  // the two differ and a share or cap is set).
  const detail::Verifier verifier(source, target, correspondences);
  const bool prescreen = (config.prescreen_share > 0.f || config.max_verified > 0) && &candidates != &correspondences;
  std::unique_ptr<detail::Verifier> graph_verifier;
  if (prescreen) graph_verifier = std::make_unique<detail::Verifier>(source, target, candidates);
  const double min_spread = static_cast<double>(config.min_spread_ratio) * inlier_threshold;
  std::vector<Hypothesis> hyp =
      fit_cliques(selected.chosen, cg, s, t, min_spread, prescreen ? *graph_verifier : verifier, inlier_threshold,
                  threads, parallel);
  if (prescreen) result.num_verified = prescreen_and_verify(hyp, config, verifier, inlier_threshold, threads, parallel);
  result.hypotheses = distinct_hypotheses(hyp, config.keep_hypotheses);
  const int best = best_hypothesis(hyp, prescreen, result);
  if (best < 0 || hyp[static_cast<std::size_t>(best)].inliers < 3) return result;
  result.best_clique_inliers = static_cast<int>(hyp[static_cast<std::size_t>(best)].inliers);
  result.best_clique_size = static_cast<int>(selected.chosen[static_cast<std::size_t>(best)]->members.size());

  // 6. Least-squares refit on the inliers while the set grows.
  Eigen::Matrix4d T = hyp[static_cast<std::size_t>(best)].T;
  std::vector<int> inliers = detail::refit_winner(verifier, source, target, correspondences, inlier_threshold,
                                                  min_spread, config.refine_rounds, T);
  if (inliers.size() < 3) return result;
  result.converged = true;
  result.T_target_source = T;
  result.inliers = std::move(inliers);
  return result;
}

Estimate MacEstimator::estimate(const Points& source, const Points& target, const MatchSet& matches, float threshold,
                                int keep_hypotheses) const {
  Stopwatch watch;
  MacConfig config = config_;
  config.keep_hypotheses = keep_hypotheses;
  // Passing the mutual list twice (not a copy) tells estimate_rigid_mac there is no separate verification list.
  const Correspondences& verification = verify_candidates_ > 0 ? matches.verification() : matches.mutual;
  MacResult mac = estimate_rigid_mac(source, target, matches.mutual, verification, threshold, config, threads_);
  if (verify_candidates_ > 0 && mac.converged) {  // the result speaks about the mutual matches, as every estimator's
    mac.inliers = registration_inliers(source, target, matches.mutual, mac.T_target_source, threshold);
    if (mac.inliers.size() < 3) mac.converged = false;
  }
  Estimate e =
      make_estimate(name(), mac.converged, mac.T_target_source, std::move(mac.inliers), std::move(mac.hypotheses));
  e.stats.mac_candidates = mac.num_candidates;
  e.stats.mac_cliques = mac.num_cliques;
  e.stats.mac_hypotheses = mac.num_hypotheses;
  e.stats.mac_seconds = watch.seconds();
  return e;
}

}  // namespace spherenet
