// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/fpfh.hpp>
#include <spherenet/util/threads.hpp>

#include "features/pair_feature.hpp"
#include "util/pcl_quiet.hpp"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <omp.h>

#include <cmath>

// libpcl_features costs every process that loads it ~45 ms of symbol relocation (more than the rest of
// start-up), and of it we need only the pair feature below: the FPFH and normal templates are instantiated
// in our own translation units (PCL_NO_PRECOMPILE, set in CMakeLists.txt) and this specialisation stands in
// for the library's pcl::computePairFeatures.
template <>
bool pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33>::computePairFeatures(
    const pcl::PointCloud<pcl::PointXYZ>& cloud, const pcl::PointCloud<pcl::Normal>& normals, int p_idx, int q_idx,
    float& f1, float& f2, float& f3, float& f4) {
  spherenet::PairFeature pair;
  const bool ok =
      spherenet::darboux_pair_feature(cloud[p_idx].getVector4fMap(), normals[p_idx].getNormalVector4fMap(),
                                      cloud[q_idx].getVector4fMap(), normals[q_idx].getNormalVector4fMap(), pair);
  f1 = pair.theta;
  f2 = pair.alpha;
  f3 = pair.phi;
  f4 = pair.distance;
  return ok;
}

namespace spherenet {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl_cloud(const Points& points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) (*cloud)[i].getVector3fMap() = points[i];
  return cloud;
}

}  // namespace

DescriptorMatrix compute_fpfh(const Points& surface, const Points& keypoints, const FpfhConfig& config,
                              int num_threads) {
  const PclQuiet quiet;  // our results report what PCL would print
  if (!(config.voxel_size > 0.f)) throw InputError("FPFH: voxel_size must be positive (it sets the radii)");
  const unsigned threads = static_cast<unsigned>(resolve_threads(num_threads));
  auto surf = to_pcl_cloud(surface);
  auto keys = to_pcl_cloud(keypoints);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);

  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
  ne.setInputCloud(surf);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(config.normal_radius());
  ne.compute(*normals);

  pcl::PointCloud<pcl::FPFHSignature33> features;
  pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fe(threads);
  fe.setInputCloud(keys);
  fe.setSearchSurface(surf);
  fe.setInputNormals(normals);
  fe.setSearchMethod(tree);
  fe.setRadiusSearch(config.feature_radius());
  fe.compute(features);

  DescriptorMatrix out(static_cast<Eigen::Index>(keypoints.size()), 33);
  for (std::size_t i = 0; i < keypoints.size(); ++i) {
    bool finite = true;
    for (int k = 0; k < 33; ++k) finite = finite && std::isfinite(features[i].histogram[k]);
    for (int k = 0; k < 33; ++k) out(static_cast<Eigen::Index>(i), k) = finite ? features[i].histogram[k] : 0.f;
  }
  return out;
}

}  // namespace spherenet
