// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Point transform layer (paper eq. 3): translate the patch to its keypoint and rotate it so that the
// local normal becomes +Z. Only z is defined: azimuth stays free, the network is invariant to it.
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

/// z axis of the LRF at `keypoint` from the neighbours `support` (indices into `cloud`) within `radius`:
/// eigenvector of the smallest eigenvalue of M = sum w_j q_j q_j^T, w_j = (R - d_j) / sum(R - d_j),
/// q_j = p_j - keypoint. Sign: flipped so that sum_j w_j (q_j . z) >= 0 (the patch lies mostly on the
/// positive side, SHOT-style; translation invariant, unlike the reference code's origin-facing rule);
/// when that sum is ~0, the count of points above/below decides, then the eigen solver's sign.
/// Returns +Z for fewer than 3 usable neighbours.
/// Summation order of the sums above: Sequential adds neighbour after neighbour (the reference grids'
/// bits); Lanes adds four interleaved partial sums (vectorised, ~2x faster; differs in the last bits).
enum class LrfSummation { Sequential, Lanes };
Eigen::Vector3f lrf_z_axis(const Points& cloud, const std::vector<int>& support, const Point& keypoint, float radius,
                           LrfSummation summation = LrfSummation::Sequential);

/// A rotation R with R * z = +Z, well defined at both poles (z = +Z -> identity, z = -Z -> 180 deg
/// about X), otherwise the shortest-arc (Rodrigues) rotation.
Eigen::Matrix3f rotation_to_positive_z(const Eigen::Vector3f& z);

}  // namespace spherenet
