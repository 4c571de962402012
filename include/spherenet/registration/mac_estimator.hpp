// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Maximal-clique rigid estimation over a correspondence list, after MAC (Zhang, Yang, Zhang, Zhang,
// "3D Registration with Maximal Cliques", CVPR 2023). The maximal cliques of the compatibility graph are
// the consensus sets, so a small group of mutually consistent matches gives a hypothesis even when a larger
// wrong group dominates the graph:
//
//   1. candidates: the `max_candidates` correspondences with the smallest descriptor distance (ties: list
//      order).
//   2. graph: first-order compatibility C_ij (| |s_i - s_j| - |t_i - t_j| | < tau, tau =
//      compatibility_ratio x inlier_threshold; soft score S_ij = 1 - d_ij^2 / tau^2; detail::build_graph).
//      Second-order edge weight w_ij = S_ij x N_ij, N_ij the number of candidates compatible with both (as in
//      SC2-PCR); an edge with N_ij < min_common is dropped (0: the first-order graph).
//   3. maximal cliques: Bron-Kerbosch with pivoting (pivot u in P u X maximising |P n N(u)|) on bit rows,
//      the outer level in degeneracy order (Eppstein, Loeffler, Strash 2010: vertex v gets P = its later
//      neighbours, X = its earlier ones, so each maximal clique is found exactly once), vertices numbered by
//      decreasing degree so that each level tries the best-connected candidates first. Cliques smaller than
//      min_clique_size are not reported. BOUND: the search below one outer vertex makes at most
//      max_calls_per_node recursive calls and then stops that vertex (counted in
//      MacResult::truncated_nodes); the enumeration is at most n x max_calls_per_node calls. A call's pivot
//      scan costs |P u X| x (P's span in 64-bit words), which on dense graphs (3DMatch pairs: half of all
//      pairs compatible) makes a call bound alone expensive, so max_work_per_node also stops a vertex once
//      its pivot scans compared that many words (counted as truncated too).
//   4. node-guided selection: every candidate keeps the clique of largest weight (sum of w_ij over its
//      edges) among the cliques that contain it; the distinct kept cliques, heaviest first, at most
//      max_hypotheses of them, each give a weighted Kabsch fit (node weight = the sum of its edge weights
//      inside the clique; collinear cliques give none).
//   5. verification: PCL's SampleConsensusModelRegistration::countWithinDistance over ALL correspondences
//      (or a separate verification list) at inlier_threshold, the count RANSAC uses; most inliers
//      wins (ties: the heavier clique); the winner is refit on its inliers while the set grows. With a
//      separate list, prescreen_share > 0 first counts every fit over the graph's own list and counts only
//      the fits with at least that share of the best one's count over the verification list, and of those at
//      most max_verified (the best by that first count).
//
// No random numbers: the outer vertices run in parallel (OpenMP), each one's search is sequential and its
// cliques carry a key (outer position, order found) that breaks every weight tie, so the result is the
// same for any thread count.
#include <spherenet/registration/estimator.hpp>
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

struct MacConfig {
  int max_candidates = 1000;         ///< graph size cap (best by descriptor distance)
  float compatibility_ratio = 2.0f;  ///< tau = this x inlier_threshold
  int min_common = 0;                ///< edge kept only if at least this many candidates are compatible with both
  int min_clique_size = 3;           ///< smaller maximal cliques are not reported
  int max_calls_per_node = 1000;     ///< Bron-Kerbosch calls per outer vertex (the enumeration bound)
  int max_work_per_node = 10000;     ///< > 0: also stop an outer vertex once its pivot scans compared this many
                                     ///< 64-bit words (a call on a dense graph costs |P u X| x |P|/64 words,
                                     ///< so a call bound alone lets dense graphs cost far more; 0: no bound;
                                     ///< 10000 chosen on the seed-5151 tuning set: no pair lost there)
  int max_hypotheses = 1000;         ///< selected cliques fitted and verified, heaviest first
  float prescreen_share = 0.25f;     ///< > 0 with a separate verification list: a fit is counted over that list
                                     ///< only if its count over the graph's own list is at least this x the best
                                     ///< fit's there (0: every fit is counted over the verification list;
                                     ///< 0.25 chosen on the tuning set: 0.5 lost FPFH pairs there)
  int max_verified = 100;            ///< > 0 with a separate verification list: at most this many fits (the
                                     ///< best by the graph-list count) are counted over it (0: every one above
                                     ///< the share; dense 3DMatch graphs pass 300+; 100 chosen on the tuning
                                     ///< set: no pair lost there; 20: SCNN 51 / FPFH 48 of 52 / 50)
  float min_spread_ratio = 0.1f;     ///< collinear-clique test: 2nd principal std >= this x inlier_threshold
  int refine_rounds = 10;            ///< least-squares refits of the winner while its inlier set grows
  int keep_hypotheses = 0;           ///< > 0: MacResult::hypotheses keeps the best this many distinct clique fits
                                     ///< by inlier count (PosePool, 5 deg / 0.10 m)
};

struct MacResult {
  bool converged = false;  ///< false: no clique fit with >= 3 inliers (T_target_source is then identity)
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  std::vector<int> inliers;     ///< indices into the verification list (ascending), |T s - t| < threshold
  int num_candidates = 0;       ///< correspondences in the graph (<= max_candidates)
  long num_edges = 0;           ///< edges of the clique graph (after min_common)
  long num_cliques = 0;         ///< maximal cliques of >= min_clique_size found
  int truncated_nodes = 0;      ///< outer vertices whose search hit max_calls_per_node
  int num_selected = 0;         ///< distinct cliques kept by the node-guided selection (before max_hypotheses)
  int num_hypotheses = 0;       ///< fitted cliques that gave a non-degenerate transform
  int num_verified = 0;         ///< of those, counted over the verification list (all but the prescreened-out)
  int best_clique_size = 0;     ///< the winning clique's size
  int best_clique_inliers = 0;  ///< the winning clique fit's count before the refit
  std::vector<PoseCandidate> hypotheses;  ///< keep_hypotheses > 0: clique fits (not refit), most inliers first
};

/// Throws InputError for a threshold or configuration no estimation can use.
void check_mac_config(const MacConfig& config, float inlier_threshold);

/// MAC-style estimation of T_target_source (see the file comment). Fewer than 3 correspondences, or no
/// consistent clique, give converged = false. Throws InputError (check_mac_config), std::out_of_range for a
/// correspondence index outside its keypoint set. `num_threads` <= 0: resolve_threads.
MacResult estimate_rigid_mac(const Points& source, const Points& target, const Correspondences& correspondences,
                             float inlier_threshold, const MacConfig& config = {}, int num_threads = 0);

/// The same with two lists: the graph from `candidates`, every hypothesis verified over `verification`.
MacResult estimate_rigid_mac(const Points& source, const Points& target, const Correspondences& candidates,
                             const Correspondences& verification, float inlier_threshold, const MacConfig& config = {},
                             int num_threads = 0);

/// MAC behind the Estimator interface. verify_candidates > 0: the clique fits are verified (and the winner refit)
/// over the match stage's top-k candidates of both directions, where a true match that is not the mutual nearest
/// neighbour still counts; the result's inliers are then re-counted over the mutual matches (fewer than 3: no
/// result). 0: verified over the mutual matches.
class MacEstimator final : public Estimator {
 public:
  MacEstimator(MacConfig config, int verify_candidates, int num_threads)
      : config_(config), verify_candidates_(verify_candidates), threads_(num_threads) {}
  std::string name() const override { return "mac"; }
  int candidate_k() const override { return verify_candidates_; }
  Estimate estimate(const Points& source, const Points& target, const MatchSet& matches, float threshold,
                    int keep_hypotheses) const override;

 private:
  MacConfig config_;
  int verify_candidates_;
  int threads_;
};

}  // namespace spherenet
