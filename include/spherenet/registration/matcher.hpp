// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

struct MatcherConfig {
  bool mutual = true;  ///< keep only pairs that are each other's nearest neighbour
};

/// Exact nearest neighbours in descriptor space (L2) from every source row to the target rows; with
/// `mutual`, only pairs that are also nearest from target to source survive. Output is sorted by source
/// index. Both matrices need the same number of columns.
///
/// "Exact" means: the same answer as a brute-force scan that computes sum_k (a_k - b_k)^2 in float in
/// column order and keeps the lowest index on a tie (brute_force_nearest below). The work is one blocked
/// matrix product (|b|^2 - 2 a.b, OpenMP over row blocks) that serves both directions at once; every row
/// whose runner-up lies within the product's rounding bound of its best is re-decided with the exact
/// distance, so rounding never changes a match. Results do not depend on the thread count.
Correspondences match_descriptors(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                  const MatcherConfig& config = {}, int num_threads = 0);

/// The definition match_descriptors() reproduces: for each query row, the data row with the smallest
/// float sum_k (q_k - d_k)^2 (lowest index on ties). O(rows x rows); for tests and references.
std::vector<int> brute_force_nearest(const DescriptorMatrix& data, const DescriptorMatrix& queries);

/// A richer candidate set for compatibility-guided estimators: the k nearest target rows of every source
/// row and the k nearest source rows of every target row, merged (each pair once), sorted by source then
/// distance.
struct CandidateConfig {
  int k = 3;  ///< neighbours per row in each direction (>= 1)
};

struct Candidate {
  Correspondence match;  ///< keypoint indices and the exact descriptor distance
  bool mutual = false;   ///< each is the other's nearest neighbour (the match_descriptors set)
  float ratio = 1.f;     ///< distance / distance of the second-nearest in the pair's source row (Lowe's
                         ///< ratio; smaller is more distinctive; 1 when the row has one neighbour)
  int rank_source = -1;  ///< 0-based rank of the target among the source row's neighbours (-1: not in its k)
  int rank_target = -1;  ///< 0-based rank of the source among the target row's neighbours (-1: not in its k)
};

/// Candidates for k >= 1 (k = 1: the nearest neighbours of both directions, the mutual ones flagged).
/// Ranks and ratios come from the exact distances of each row's k + 1 best by the blocked product.
/// `mutual` (optional, k <= 3): also the mutual matches exactly as match_descriptors returns them with
/// mutual = true (from the same product; a flagged list can miss a pair whose exact nearest neighbour was
/// decided by the full scan of near-tied rows, outside the row's nominees).
std::vector<Candidate> match_candidates(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                        const CandidateConfig& config = {}, int num_threads = 0,
                                        Correspondences* mutual = nullptr);

/// The correspondences of a candidate list, in its order (for estimators that take Correspondences).
Correspondences to_correspondences(const std::vector<Candidate>& candidates);

/// The match stage's output: what the estimators get.
struct MatchSet {
  Correspondences mutual;      ///< the registration's correspondences: mutual nearest neighbours (or every
                               ///< nearest neighbour with MatcherConfig::mutual off); results index these
  Correspondences candidates;  ///< the top-k nearest of both directions, ranked mutual first, then by Lowe's
                               ///< ratio and distance; empty when no estimator asked for them
  /// The list hypotheses are scored over: the candidates where there are some, else the mutual matches.
  const Correspondences& verification() const { return candidates.empty() ? mutual : candidates; }
};

/// The match stage: the mutual matches (every nearest neighbour without config.mutual) and, for
/// candidate_k > 0, the top-k candidates of both directions ranked mutual first, then by Lowe's ratio,
/// distance and indices. For k <= 3 with mutual matching one pass gives both lists (its mutual matches are
/// match_descriptors' exactly).
MatchSet match_features(const DescriptorMatrix& source, const DescriptorMatrix& target, const MatcherConfig& config,
                        int candidate_k, int num_threads = 0);

}  // namespace spherenet
