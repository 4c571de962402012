// SPDX-License-Identifier: BSD-3-Clause
// Descriptor matching as one blocked matrix product. 5000 x 5000 descriptors of 32 floats are 0.8 G
// multiply-adds: a GEMM does them in tens of milliseconds, where a kd-tree in 32-D visits most of the
// tree per query. The product only nominates; the exact distance decides wherever rounding could.
#include <spherenet/registration/matcher.hpp>
#include <spherenet/util/threads.hpp>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

namespace spherenet {
namespace {

constexpr int kRowBlock = 64;     // query rows per product tile (one OpenMP work item)
constexpr int kColBlock = 512;    // data rows per tile: 64 x 512 floats = 128 KiB of scores
constexpr int kTrackNearest = 4;  // nominees kept per row for the exact nearest-neighbour decision
constexpr float kInf = std::numeric_limits<float>::infinity();

// sum_k (a_k - b_k)^2 in column order: the definition every decision is made by.
inline float exact_squared_distance(const float* a, const float* b, int dim) {
  float sum = 0.f;
  for (int k = 0; k < dim; ++k) {
    const float d = a[k] - b[k];
    sum += d * d;
  }
  return sum;
}

// The `slots` smallest (score, index) pairs of each of `rows` rows, ascending; empty slots are +inf / -1.
class TopK {
 public:
  TopK(Eigen::Index rows, int slots)
      : slots_(slots),
        score_(static_cast<std::size_t>(rows) * slots, kInf),
        index_(static_cast<std::size_t>(rows) * slots, -1),
        last_(static_cast<std::size_t>(rows), kInf) {}

  int slots() const { return slots_; }
  const float* score(Eigen::Index row) const { return score_.data() + row * slots_; }
  const int* index(Eigen::Index row) const { return index_.data() + row * slots_; }
  /// Each row's last kept score, contiguous: an offer with a larger score changes nothing.
  const float* last_scores() const { return last_.data(); }

  void offer(Eigen::Index row, float s, int idx) {
    float* sc = score_.data() + row * slots_;
    int* ix = index_.data() + row * slots_;
    const int last = slots_ - 1;
    if (!before(s, idx, sc[last], ix[last])) return;
    int pos = last;
    while (pos > 0 && before(s, idx, sc[pos - 1], ix[pos - 1])) {
      sc[pos] = sc[pos - 1];
      ix[pos] = ix[pos - 1];
      --pos;
    }
    sc[pos] = s;
    ix[pos] = idx;
    last_[static_cast<std::size_t>(row)] = sc[last];
  }

  void merge(const TopK& other) {
    const Eigen::Index rows = static_cast<Eigen::Index>(score_.size()) / slots_;
    for (Eigen::Index r = 0; r < rows; ++r)
      for (int k = 0; k < slots_ && other.index(r)[k] >= 0; ++k) offer(r, other.score(r)[k], other.index(r)[k]);
  }

 private:
  // A strict total order on (score, index), so the kept set is the same whatever the offer order.
  static bool before(float s, int i, float s_ref, int i_ref) {
    return s < s_ref || (s == s_ref && (i_ref < 0 || i < i_ref));
  }
  int slots_;
  std::vector<float> score_;
  std::vector<int> index_;
  std::vector<float> last_;
};

// Nominees of both directions from one pass over A B^T: for row i of A the targets j with the smallest
// |b_j|^2 - 2 a_i.b_j (= |a_i - b_j|^2 - |a_i|^2), and for row j of B the rows i with the smallest
// |a_i|^2 - 2 a_i.b_j. Tiles are fixed by the matrix sizes, so every score is the same at any thread count.
struct Nominees {
  TopK a_to_b, b_to_a;
};

// One row i of A against the b-rows [j0, j0 + nj) of a tile (col: their dot products with a_i). A first,
// vectorisable pass marks the pairs whose score reaches either row's last kept one (most pairs do not);
// only those are offered, in the order all of them were, so both lists end as they would. A list's last
// score only falls while the pass runs on, so the mark never misses a pair that an offer would take.
void offer_column(const float* col, Eigen::Index i, float a_norm2, const float* b_norm2, Eigen::Index j0,
                  Eigen::Index nj, TopK& a_to_b, TopK& b_to_a, std::vector<unsigned char>& near) {
  const float a_last = a_to_b.last_scores()[i];
  const float* b_last = b_to_a.last_scores() + j0;
  for (Eigen::Index j = 0; j < nj; ++j) {
    const float two_dot = 2.f * col[j];
    near[static_cast<std::size_t>(j)] = (b_norm2[j] - two_dot <= a_last) | (a_norm2 - two_dot <= b_last[j]);
  }
  for (Eigen::Index j = 0; j < nj; ++j) {
    if (!near[static_cast<std::size_t>(j)]) continue;
    const float two_dot = 2.f * col[j];
    a_to_b.offer(i, b_norm2[j] - two_dot, static_cast<int>(j0 + j));
    b_to_a.offer(j0 + j, a_norm2 - two_dot, static_cast<int>(i));
  }
}

Nominees nominate(const DescriptorMatrix& a, const DescriptorMatrix& b, int slots, int threads) {
  const Eigen::VectorXf a_norm2 = a.rowwise().squaredNorm();
  const Eigen::VectorXf b_norm2 = b.rowwise().squaredNorm();
  Nominees out{TopK(a.rows(), slots), TopK(b.rows(), slots)};
  const Eigen::Index row_blocks = (a.rows() + kRowBlock - 1) / kRowBlock;
#pragma omp parallel num_threads(threads)
  {
    TopK b_local(b.rows(), slots);
    Eigen::MatrixXf dots;
    std::vector<unsigned char> near(static_cast<std::size_t>(kColBlock));
#pragma omp for schedule(dynamic, 1)
    for (Eigen::Index blk = 0; blk < row_blocks; ++blk) {
      const Eigen::Index i0 = blk * kRowBlock;
      const Eigen::Index ni = std::min<Eigen::Index>(kRowBlock, a.rows() - i0);
      for (Eigen::Index j0 = 0; j0 < b.rows(); j0 += kColBlock) {
        const Eigen::Index nj = std::min<Eigen::Index>(kColBlock, b.rows() - j0);
        dots.noalias() = b.middleRows(j0, nj) * a.middleRows(i0, ni).transpose();  // nj x ni, column per a-row
        for (Eigen::Index i = 0; i < ni; ++i)
          offer_column(dots.col(i).data(), i0 + i, a_norm2(i0 + i), b_norm2.data() + j0, j0, nj, out.a_to_b, b_local,
                       near);
      }
    }
#pragma omp critical(spherenet_matcher_merge)
    out.b_to_a.merge(b_local);
  }
  return out;
}

// Bound on how far a product score can sit from the exact distance's ranking. With u = eps / 2 and
// S = |q|^2 + max |d|^2: the exact float distance is within 2 dim u S of the real one, the product score
// within 2 (dim + 2) u S, and a row can only beat the nominated best by twice their sum, (8 dim + 8) u S;
// this is twice that.
float rounding_margin(float query_norm2, float max_data_norm2, int dim) {
  const float eps = std::numeric_limits<float>::epsilon();
  return 8.f * static_cast<float>(dim + 2) * eps * (query_norm2 + max_data_norm2) + 1e-30f;
}

// Exact nearest row of `data` for query row q, decided among the nominees. When more rows than the
// nominee slots are within the rounding margin (near-duplicate descriptors, e.g. the zero rows of
// keypoints whose feature is undefined), the row is scored again against all data (one matrix-vector
// product) and every row within the margin of that best is decided by the exact distance.
int exact_nearest(const DescriptorMatrix& data, const Eigen::VectorXf& data_norm2, const float* q, const TopK& top,
                  Eigen::Index row, float margin, float* distance2) {
  const int dim = static_cast<int>(data.cols());
  const float* sc = top.score(row);
  const int* ix = top.index(row);
  if (ix[0] < 0) return -1;
  int best = -1;
  float best_d2 = kInf;
  auto consider = [&](int j) {
    const float d2 = exact_squared_distance(q, data.row(j).data(), dim);
    if (d2 < best_d2 || (d2 == best_d2 && j < best)) {
      best_d2 = d2;
      best = j;
    }
  };
  const int last = top.slots() - 1;
  if (ix[last] >= 0 && sc[last] <= sc[0] + margin) {
    const Eigen::Map<const Eigen::VectorXf> query(q, dim);
    const Eigen::VectorXf scores = data_norm2 - 2.f * (data * query);
    const float limit = scores.minCoeff() + margin;
    for (int j = 0; j < static_cast<int>(data.rows()); ++j)
      if (scores(j) <= limit) consider(j);
  } else {
    for (int k = 0; k <= last && ix[k] >= 0 && sc[k] <= sc[0] + margin; ++k) consider(ix[k]);
  }
  *distance2 = best_d2;
  return best;
}

std::vector<int> resolve_nearest(const DescriptorMatrix& data, const DescriptorMatrix& queries, const TopK& top,
                                 int threads, std::vector<float>* distances) {
  const int dim = static_cast<int>(data.cols());
  const Eigen::VectorXf data_norm2 = data.rowwise().squaredNorm();
  const float max_norm2 = data.rows() > 0 ? data_norm2.maxCoeff() : 0.f;
  std::vector<int> nn(static_cast<std::size_t>(queries.rows()), -1);
  if (distances) distances->assign(nn.size(), 0.f);
  const long n = static_cast<long>(queries.rows());
#pragma omp parallel for num_threads(threads) schedule(dynamic, 64)
  for (long i = 0; i < n; ++i) {
    const float* q = queries.row(i).data();
    float d2 = 0.f;
    const float margin = rounding_margin(queries.row(i).squaredNorm(), max_norm2, dim);
    nn[static_cast<std::size_t>(i)] = exact_nearest(data, data_norm2, q, top, i, margin, &d2);
    if (distances) (*distances)[static_cast<std::size_t>(i)] = std::sqrt(std::max(d2, 0.f));
  }
  return nn;
}

void check_widths(const DescriptorMatrix& source, const DescriptorMatrix& target, const char* who) {
  if (source.cols() != target.cols())
    throw InputError(std::string(who) + ": descriptor sizes differ (" + std::to_string(source.cols()) + " vs " +
                     std::to_string(target.cols()) + ")");
}

}  // namespace

std::vector<int> brute_force_nearest(const DescriptorMatrix& data, const DescriptorMatrix& queries) {
  check_widths(data, queries, "brute_force_nearest");
  const int dim = static_cast<int>(data.cols());
  std::vector<int> nn(static_cast<std::size_t>(queries.rows()), -1);
  for (Eigen::Index i = 0; i < queries.rows(); ++i) {
    float best = kInf;
    for (Eigen::Index j = 0; j < data.rows(); ++j) {
      const float d2 = exact_squared_distance(queries.row(i).data(), data.row(j).data(), dim);
      if (d2 < best) {
        best = d2;
        nn[static_cast<std::size_t>(i)] = static_cast<int>(j);
      }
    }
  }
  return nn;
}

Correspondences match_descriptors(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                  const MatcherConfig& config, int num_threads) {
  check_widths(source, target, "match_descriptors");
  Correspondences out;
  if (source.rows() == 0 || target.rows() == 0) return out;
  const int threads = resolve_threads(num_threads);
  const Nominees nominees = nominate(source, target, kTrackNearest, threads);
  std::vector<float> dist;
  const std::vector<int> s2t = resolve_nearest(target, source, nominees.a_to_b, threads, &dist);
  std::vector<int> t2s;
  if (config.mutual) t2s = resolve_nearest(source, target, nominees.b_to_a, threads, nullptr);
  out.reserve(s2t.size());
  for (std::size_t s = 0; s < s2t.size(); ++s) {
    const int t = s2t[s];
    if (t < 0) continue;
    if (config.mutual && t2s[static_cast<std::size_t>(t)] != static_cast<int>(s)) continue;
    out.push_back({static_cast<int>(s), t, dist[s]});
  }
  return out;
}

std::vector<Candidate> match_candidates(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                        const CandidateConfig& config, int num_threads, Correspondences* mutual) {
  check_widths(source, target, "match_candidates");
  if (config.k < 1) throw InputError("match_candidates: k must be >= 1");
  if (mutual != nullptr && config.k + 1 > kTrackNearest)
    throw InputError("match_candidates: the mutual matches come with k <= " + std::to_string(kTrackNearest - 1));
  std::vector<Candidate> out;
  if (mutual != nullptr) mutual->clear();
  if (source.rows() == 0 || target.rows() == 0) return out;
  const int threads = resolve_threads(num_threads);
  const int dim = static_cast<int>(source.cols());
  const Nominees nominees = nominate(source, target, std::max(config.k + 1, kTrackNearest), threads);
  std::vector<float> dist;
  const std::vector<int> s2t = resolve_nearest(target, source, nominees.a_to_b, threads, mutual ? &dist : nullptr);
  const std::vector<int> t2s = resolve_nearest(source, target, nominees.b_to_a, threads, nullptr);
  if (mutual != nullptr)  // match_descriptors' loop over the same nominees (k + 1 <= kTrackNearest)
    for (std::size_t s = 0; s < s2t.size(); ++s) {
      const int t = s2t[s];
      if (t >= 0 && t2s[static_cast<std::size_t>(t)] == static_cast<int>(s))
        mutual->push_back({static_cast<int>(s), t, dist[s]});
    }

  // One row's nominees by exact distance: (distance, other index), ascending.
  auto ranked = [&](const DescriptorMatrix& rows, const DescriptorMatrix& others, const TopK& top, Eigen::Index r) {
    std::vector<std::pair<float, int>> list;
    for (int k = 0; k < top.slots() && top.index(r)[k] >= 0; ++k) {
      const int o = top.index(r)[k];
      list.emplace_back(std::sqrt(exact_squared_distance(rows.row(r).data(), others.row(o).data(), dim)), o);
    }
    std::sort(list.begin(), list.end());
    return list;
  };

  std::map<std::pair<int, int>, Candidate> merged;  // (source, target) -> candidate, ordered for output
  std::vector<float> second(static_cast<std::size_t>(source.rows()), 0.f);
  for (Eigen::Index s = 0; s < source.rows(); ++s) {
    const auto list = ranked(source, target, nominees.a_to_b, s);
    second[static_cast<std::size_t>(s)] = list.size() > 1 ? list[1].first : 0.f;
    for (int k = 0; k < config.k && k < static_cast<int>(list.size()); ++k) {
      Candidate& c = merged[{static_cast<int>(s), list[static_cast<std::size_t>(k)].second}];
      c.match = {static_cast<int>(s), list[static_cast<std::size_t>(k)].second,
                 list[static_cast<std::size_t>(k)].first};
      c.rank_source = k;
    }
  }
  for (Eigen::Index t = 0; t < target.rows(); ++t) {
    const auto list = ranked(target, source, nominees.b_to_a, t);
    for (int k = 0; k < config.k && k < static_cast<int>(list.size()); ++k) {
      Candidate& c = merged[{list[static_cast<std::size_t>(k)].second, static_cast<int>(t)}];
      c.match = {list[static_cast<std::size_t>(k)].second, static_cast<int>(t),
                 list[static_cast<std::size_t>(k)].first};
      c.rank_target = k;
    }
  }
  out.reserve(merged.size());
  for (auto& [key, c] : merged) {
    const float sec = second[static_cast<std::size_t>(key.first)];
    c.ratio = sec > 0.f ? c.match.descriptor_distance / sec : 1.f;
    c.mutual = s2t[static_cast<std::size_t>(key.first)] == key.second &&
               t2s[static_cast<std::size_t>(key.second)] == key.first;
    out.push_back(c);
  }
  std::stable_sort(out.begin(), out.end(), [](const Candidate& x, const Candidate& y) {
    return x.match.source != y.match.source ? x.match.source < y.match.source
                                            : x.match.descriptor_distance < y.match.descriptor_distance;
  });
  return out;
}

Correspondences to_correspondences(const std::vector<Candidate>& candidates) {
  Correspondences out;
  out.reserve(candidates.size());
  for (const Candidate& c : candidates) out.push_back(c.match);
  return out;
}

namespace {

// Candidates ranked mutual first, then by ratio, distance and indices (a total order).
Correspondences ranked(std::vector<Candidate> c) {
  std::sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) {
    if (a.mutual != b.mutual) return a.mutual;
    if (a.ratio != b.ratio) return a.ratio < b.ratio;
    if (a.match.descriptor_distance != b.match.descriptor_distance)
      return a.match.descriptor_distance < b.match.descriptor_distance;
    if (a.match.source != b.match.source) return a.match.source < b.match.source;
    return a.match.target < b.match.target;
  });
  return to_correspondences(c);
}

}  // namespace

MatchSet match_features(const DescriptorMatrix& source, const DescriptorMatrix& target, const MatcherConfig& config,
                        int candidate_k, int num_threads) {
  MatchSet m;
  CandidateConfig cc;
  cc.k = candidate_k;
  if (candidate_k >= 1 && candidate_k <= 3 && config.mutual) {
    m.candidates = ranked(match_candidates(source, target, cc, num_threads, &m.mutual));
    return m;
  }
  m.mutual = match_descriptors(source, target, config, num_threads);
  if (candidate_k > 0) m.candidates = ranked(match_candidates(source, target, cc, num_threads));
  return m;
}

}  // namespace spherenet
