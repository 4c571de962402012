// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/icp.hpp>

#include <spherenet/points/voxel_grid.hpp>

#include "util/pcl_quiet.hpp"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp_nl.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>

#include <cmath>

namespace spherenet {
namespace {

using CloudN = pcl::PointCloud<pcl::PointNormal>;

CloudN::Ptr with_normals(const Points& points, float voxel, float normal_radius) {
  const Points down = voxel_downsample(points, voxel);
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  xyz->resize(down.size());
  for (std::size_t i = 0; i < down.size(); ++i) (*xyz)[i].getVector3fMap() = down[i];
  pcl::PointCloud<pcl::Normal> normals;
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(xyz);
  ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  ne.setRadiusSearch(normal_radius);
  ne.compute(normals);
  CloudN::Ptr out(new CloudN);
  for (std::size_t i = 0; i < down.size(); ++i) {
    const auto& n = normals[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) continue;
    pcl::PointNormal p;
    p.getVector3fMap() = down[i];
    p.normal_x = n.normal_x;
    p.normal_y = n.normal_y;
    p.normal_z = n.normal_z;
    p.curvature = n.curvature;
    out->push_back(p);
  }
  return out;
}

}  // namespace

struct IcpCloud::Data {
  CloudN::Ptr cloud;
  pcl::search::KdTree<pcl::PointNormal>::Ptr tree;
};

namespace {

// The mean squared distance from the moved source points to their nearest target point, of those within
// `gate`. (PCL's getFitnessScore compares its range with squared distances, and scores its own last pose.)
double fitness(const IcpCloud& source, const IcpCloud& target, const Eigen::Matrix4d& T, float gate) {
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  pcl::Indices nearest(1);
  std::vector<float> d2(1);
  double sum = 0.0;
  std::size_t n = 0;
  for (const pcl::PointNormal& p : *source.data().cloud) {
    pcl::PointNormal q;
    q.getVector3fMap() = R * p.getVector3fMap() + t;
    if (target.data().tree->nearestKSearch(q, 1, nearest, d2) == 1 && d2[0] <= gate * gate) {
      sum += d2[0];
      ++n;
    }
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace

IcpCloud::IcpCloud(const Points& points, const IcpConfig& config) {
  const PclQuiet quiet;
  auto data = std::make_shared<Data>();
  data->cloud = with_normals(points, config.voxel_size, 2.5f * config.voxel_size);
  data->tree.reset(new pcl::search::KdTree<pcl::PointNormal>);
  if (!data->cloud->empty()) data->tree->setInputCloud(data->cloud);
  data_ = std::move(data);
}

std::size_t IcpCloud::size() const { return data_->cloud->size(); }

IcpResult refine_icp(const IcpCloud& source, const IcpCloud& target, const Eigen::Matrix4d& initial,
                     const IcpConfig& config) {
  const PclQuiet quiet;  // our results report what PCL would print
  IcpResult result;
  result.T_target_source = initial;
  if (source.size() < 10 || target.size() < 10) return result;
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;  // point-to-plane
  icp.setInputSource(source.data().cloud);
  icp.setInputTarget(target.data().cloud);
  icp.setSearchMethodTarget(target.data().tree, true);  // the target's tree, built once
  icp.setMaximumIterations(config.max_iterations);
  icp.setTransformationEpsilon(1e-8);
  std::vector<float> gates{config.max_correspondence_distance};
  if (config.fine_stage && config.voxel_size < config.max_correspondence_distance) gates.push_back(config.voxel_size);
  CloudN aligned;
  float gate_used = 0.f;
  for (const float gate : gates) {  // a fine stage that fails keeps the wide stage's result
    icp.setMaxCorrespondenceDistance(gate);
    icp.align(aligned, result.T_target_source.cast<float>());
    if (!icp.hasConverged()) break;
    result.T_target_source = icp.getFinalTransformation().cast<double>();
    result.converged = true;
    gate_used = gate;
  }
  if (!result.converged) return result;  // still `initial`
  result.fitness = fitness(source, target, result.T_target_source, gate_used);
  result.rmse = std::sqrt(result.fitness);
  return result;
}

IcpResult refine_icp(const Points& source, const Points& target, const Eigen::Matrix4d& initial,
                     const IcpConfig& config) {
  return refine_icp(IcpCloud(source, config), IcpCloud(target, config), initial, config);
}

}  // namespace spherenet
