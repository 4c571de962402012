// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

namespace spherenet {

struct IcpConfig {
  float voxel_size = 0.025f;  ///< both clouds are downsampled to this first
  float max_correspondence_distance = 0.05f;
  int max_iterations = 30;
};

struct IcpResult {
  bool converged = false;
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  double fitness = 0.0;  ///< mean squared distance of the final correspondences (PCL's fitness score), m^2
  double rmse = 0.0;     ///< sqrt(fitness), metres
};

/// Point-to-plane ICP (PCL IterativeClosestPointWithNormals) starting from `initial`.
IcpResult refine_icp(const Points& source, const Points& target, const Eigen::Matrix4d& initial,
                     const IcpConfig& config = {});

}  // namespace spherenet
