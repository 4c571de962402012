// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Core value types shared by every module. Deliberately light: Eigen and std only, so that
// including a spherenet header never pulls PCL or libtorch into a user's translation unit.
#include <Eigen/Dense>  // Core + LU/QR/Geometry: inverse() and friends must be defined wherever used
#include <Eigen/StdVector>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace spherenet {

using Point = Eigen::Vector3f;
/// A point cloud as plain xyz coordinates in metres.
using Points = std::vector<Point, Eigen::aligned_allocator<Point>>;
/// Points in double precision, as read from a file (e.g. georeferenced coordinates).
using PointsD = std::vector<Eigen::Vector3d>;
/// One descriptor per row (row-major so a row is contiguous, as FLANN and libtorch want it).
using DescriptorMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// A putative match: index into the source keypoints, index into the target keypoints.
struct Correspondence {
  int source = -1;
  int target = -1;
  float descriptor_distance = 0.f;
};
using Correspondences = std::vector<Correspondence>;

/// Bad input the caller can fix (missing file, malformed header, too few points, wrong model file).
/// Apps map it to exit code 2; everything else that escapes is an internal error.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace spherenet
