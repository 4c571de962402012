// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Optional adapters between PCL clouds and spherenet's plain Points. Include this only where PCL is
// already used; the library itself is PCL-agnostic at its interface, so the consumer needs PCL's
// include path for this header (find_package(PCL) in the consumer's CMake).
#include <pcl/point_cloud.h>
#include <spherenet/types.hpp>

#include <cmath>

namespace spherenet {

/// Copies the finite xyz of any PCL point type.
template <typename PointT>
Points from_pcl(const pcl::PointCloud<PointT>& cloud) {
  Points out;
  out.reserve(cloud.size());
  for (const auto& p : cloud.points)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) out.emplace_back(p.x, p.y, p.z);
  return out;
}

template <typename PointT>
pcl::PointCloud<PointT> to_pcl(const Points& points) {
  pcl::PointCloud<PointT> out;
  out.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    out[i].x = points[i].x();
    out[i].y = points[i].y();
    out[i].z = points[i].z();
  }
  return out;
}

}  // namespace spherenet
