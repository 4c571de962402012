// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Ground truth for fragment pairs, as the 3DMatch / 3DLoMatch benchmark files state it:
//  * overlap(i, j): fraction of points with a neighbour in the other fragment within `radius` after exact
//    alignment, computed both ways; we report the smaller of the two fractions (a pair counts as > 30 % only
//    if it is so from both sides).
//  * T_i_j = inv(pose_i) * pose_j maps points of fragment j into the frame of fragment i.
//  * info: 6x6 information matrix sum J^T J over the correspondences (points of j mapped into i with a neighbour
//    in i within `radius`), J = [I | -[p]x] with p in frame i, ordered (translation, rotation) like the RR metric;
//    at most `info_max_correspondences` (the official files cap the count at 5000).
#include <spherenet/types.hpp>

#include <Eigen/Geometry>
#include <vector>

namespace spherenet::synth {

struct OverlapConfig {
  double radius = 0.0375;      ///< m, neighbour distance for overlap and correspondences (3DMatch / Predator)
  double min_overlap = 0.1;    ///< pairs below are not written (3DLoMatch lower bound)
  double match_overlap = 0.3;  ///< >= this: 3DMatch; [min_overlap, match_overlap): 3DLoMatch
  int max_samples = 20000;     ///< points per fragment used to estimate overlap (evenly strided)
  int info_max_correspondences = 5000;
  void validate() const;  ///< throws InputError
};

using Poses = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct PairGt {
  int i = 0, j = 0;
  double overlap = 0;     ///< min of the two directional fractions
  double overlap_ij = 0;  ///< fraction of fragment i points with a neighbour in j
  double overlap_ji = 0;  ///< fraction of fragment j points with a neighbour in i
  Eigen::Matrix4d T_i_j = Eigen::Matrix4d::Identity();
  Matrix6d info = Matrix6d::Zero();
  int correspondences = 0;  ///< used for info
};

/// Information matrix of a set of points p (frame i): sum over p of J^T J with J = [I | -[p]x].
Matrix6d information_matrix(const Points& points_in_i);

/// All pairs i < j with overlap >= min_overlap. `fragments` are in their own frames; `poses` are T_world_fragment.
/// OpenMP over pairs; output sorted by (i, j) and independent of the thread count.
std::vector<PairGt> compute_pair_gt(const std::vector<Points>& fragments, const Poses& poses,
                                    const OverlapConfig& config);

}  // namespace spherenet::synth
