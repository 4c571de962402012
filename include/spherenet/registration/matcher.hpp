// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

namespace spherenet {

struct MatcherConfig {
  bool mutual = true;  ///< keep only pairs that are each other's nearest neighbour
};

/// Nearest neighbours in descriptor space (FLANN exact kd-tree, L2) from every source row to the target
/// rows; with `mutual`, only pairs that are also nearest from target to source survive. Output is sorted
/// by source index. Both matrices need the same number of columns.
Correspondences match_descriptors(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                  const MatcherConfig& config = {}, int num_threads = 0);

}  // namespace spherenet
