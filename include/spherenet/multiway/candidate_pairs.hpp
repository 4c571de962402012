// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Which pairs of a scene are registered: all of them for a small scene; otherwise each scan with the next
// few along the sequence plus its nearest scans by a global descriptor (loop candidates).
#include <spherenet/types.hpp>

#include <utility>
#include <vector>

namespace spherenet {

struct PairingConfig {
  int all_pairs_max_scans = 20;  ///< up to this many scans every pair is tried
  int sequential_window = 5;     ///< beyond: each scan with the K scans that follow it (--sequential K)
  int loop_candidates = 5;       ///< ... and with its M nearest scans by global descriptor (--loop-candidates M)
};

/// A scan's global descriptor: the mean and the element-wise max of its local descriptors, each half
/// L2-normalised, the whole L2-normalised (so that a dot product is a cosine in [-1, 1]).
Eigen::VectorXf global_descriptor(const DescriptorMatrix& descriptors);

/// The pairs (i, j), i < j, sorted and without repeats; `globals` holds one global descriptor per scan.
std::vector<std::pair<int, int>> candidate_pairs(const std::vector<Eigen::VectorXf>& globals,
                                                 const PairingConfig& config = {});

}  // namespace spherenet
