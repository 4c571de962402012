// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Internal (not installed): the correspondence-graph machinery of the maximal-clique estimator
// (mac_estimator.cpp): the pairwise distance compatibility graph over a capped candidate list, weighted Kabsch
// fits, and PCL's SampleConsensusModelRegistration count over all correspondences (the one verification
// count every estimator and estimator.hpp's registration_inliers use), then the winner's refit.
#include <spherenet/types.hpp>

#include "util/pcl_quiet.hpp"

#include <pcl/point_types.h>
#include <pcl/sample_consensus/sac_model_registration.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace spherenet::detail {

// Below this many candidates an estimate takes a few ms and threads do not pay (on a loaded machine a
// parallel region can cost more than the work).
constexpr int kParallelMin = 1000;

// PCL's registration model over the whole correspondence list: row i of both clouds is correspondence i.
// Its countWithinDistance / selectWithinDistance are the verification count of every estimator.
class Verifier {
 public:
  Verifier(const Points& source, const Points& target, const Correspondences& correspondences);
  /// Thread-safe (PCL's count is const and only reads the clouds).
  std::size_t count(const Eigen::Matrix4d& T, float threshold) const;
  std::vector<int> select(const Eigen::Matrix4d& T, float threshold) const;

 private:
  using Model = pcl::SampleConsensusModelRegistration<pcl::PointXYZ>;
  std::shared_ptr<Model> model_;
};

// A neighbour in the compatibility graph: candidate index and soft score S_ij.
struct Edge {
  int j;
  float score;
};

// The candidates' compatibility graph: C_ij = 1 if | |s_i - s_j| - |t_i - t_j| | < tau (bit rows, for
// popcounts) and adjacency lists with the soft score S_ij = 1 - d_ij^2 / tau^2 (ascending j). Symmetric.
struct Graph {
  int n = 0;
  int words = 0;                       // 64-bit words per bit row
  std::vector<std::uint64_t> bits;     // n x words
  std::vector<std::vector<Edge>> adj;  // ascending j
  const std::uint64_t* row(int i) const { return bits.data() + static_cast<std::size_t>(i) * words; }
  bool compatible(int i, int j) const { return (row(i)[j >> 6] >> (j & 63)) & 1u; }
};

/// Coordinates as columns (x, y, z) for row-wise distance computations.
using Coords = Eigen::Array<float, Eigen::Dynamic, 3>;
Coords columns(const Points& p);
/// Distances from point i to every point (Eigen's packet sqrt; IEEE-exact, so the (i, j) and (j, i)
/// entries are the same float).
void distances_from(const Coords& c, int i, Eigen::ArrayXf& out);

/// The compatibility graph of the candidates s[i] <-> t[i] at `tau` (rows in parallel above kParallelMin).
Graph build_graph(const Points& s, const Points& t, float tau, int threads);

/// Candidates compatible with both i and j (the second-order weight of a compatible pair, as in SC2-PCR; POPCNT where
/// the CPU has it).
int common_neighbours(const Graph& g, int i, int j);
/// Set bits of a[0..words) & b[0..words).
int common_bits(const std::uint64_t* a, const std::uint64_t* b, int words);

/// Weighted least-squares rigid motion a -> b (Kabsch/Umeyama without scale) in double. False when fewer
/// than 3 weighted points or when the weighted source points are (nearly) collinear: their second
/// principal standard deviation below `min_spread`, where the rotation about the line is not fixed.
bool weighted_rigid_fit(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                        const std::vector<double>& w, double min_spread, Eigen::Matrix4d& T);

/// The graph estimators' common start: throws std::out_of_range (naming `who`) when a correspondence of
/// either list indexes outside its keypoint set; false when either list has fewer than 3 correspondences
/// (no pose to fit); else fills s / t with the keypoints of the capped candidate list: the best
/// `max_candidates` by descriptor distance (ties in list order), or the list's first ones when
/// !rank_by_distance.
bool prepare_candidates(const Points& source, const Points& target, const Correspondences& candidates,
                        const Correspondences& correspondences, int max_candidates, bool rank_by_distance,
                        const char* who, Points& s, Points& t);

/// The winner's least-squares refit on its inliers over the verification list, repeated while the inlier
/// set grows (at most `rounds`; a degenerate inlier set keeps the fit). Returns the final inliers (PCL's
/// count) and sets T to the final transform.
std::vector<int> refit_winner(const Verifier& verifier, const Points& source, const Points& target,
                              const Correspondences& correspondences, float threshold, double min_spread, int rounds,
                              Eigen::Matrix4d& T);

}  // namespace spherenet::detail
