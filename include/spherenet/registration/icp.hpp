// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

#include <memory>

namespace spherenet {

struct IcpConfig {
  float voxel_size = 0.025f;  ///< both clouds are downsampled to this first
  float max_correspondence_distance = 0.05f;
  int max_iterations = 30;
  /// Then ICP again from that result with the gate at one voxel. The wide gate is what lets ICP converge
  /// from a keypoint pose; at its optimum it still pairs points up to two voxels past the border of a thin
  /// overlap, and those pull the pose by a fraction of a degree. Off where the gate is one voxel already.
  bool fine_stage = true;
};

struct IcpResult {
  bool converged = false;
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();
  double fitness = 0.0;  ///< mean squared distance of the final correspondences within the last gate, m^2
  double rmse = 0.0;     ///< sqrt(fitness), metres
};

/// A cloud prepared for point-to-plane ICP once: downsampled to config.voxel_size, with normals and a
/// search tree. A cloud that takes part in several registrations (a scan of a scene) is prepared once.
class IcpCloud {
 public:
  IcpCloud(const Points& points, const IcpConfig& config);
  std::size_t size() const;
  struct Data;  ///< the PCL cloud and tree (icp.cpp)
  const Data& data() const { return *data_; }

 private:
  std::shared_ptr<const Data> data_;
};

/// Point-to-plane ICP (PCL IterativeClosestPointWithNormals) starting from `initial`, then its fine stage.
IcpResult refine_icp(const IcpCloud& source, const IcpCloud& target, const Eigen::Matrix4d& initial,
                     const IcpConfig& config = {});
/// The same, preparing both clouds.
IcpResult refine_icp(const Points& source, const Points& target, const Eigen::Matrix4d& initial,
                     const IcpConfig& config = {});

}  // namespace spherenet
