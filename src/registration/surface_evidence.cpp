// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/surface_evidence.hpp>

#include <spherenet/points/cell_index.hpp>
#include <spherenet/points/local_normal.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/pose_verifier.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <vector>

namespace spherenet {
namespace {

// Source samples scored per pose (evenly strided over the surface): enough for shares to +-2%.
constexpr std::size_t kMaxSamples = 3000;
// "Near" for SurfaceEvidence::tight, in trust distances.
constexpr float kNearTrustDistances = 3.f;
// Free space: violating = nearer to the sensor than its surface by this many trust distances (past the
// surfaces' noise and voxel size), in direction bins of this many degrees.
constexpr float kFreeSpaceMarginTrustDistances = 4.f;
constexpr float kFreeSpaceBinDeg = 1.f;
// A target normal is fitted to the target points within this many trust distances (of a surface voxelised
// at one trust distance: about a dozen on a plane), from at least kMinNormalPoints of them.
constexpr float kNormalTrustDistances = 2.f;
constexpr std::size_t kMinNormalPoints = 5;
// Lever arms of SurfaceEvidence::constraint are in units of R = 6 trust distances.
constexpr float kLeverTrustDistances = 6.f;

Points strided_samples(const Points& cloud) {
  const std::size_t step = std::max<std::size_t>(1, (cloud.size() + kMaxSamples - 1) / kMaxSamples);
  Points out;
  out.reserve(cloud.size() / step + 1);
  for (std::size_t i = 0; i < cloud.size(); i += step) out.push_back(cloud[i]);
  return out;
}

// The smallest eigenvalue of the mean of J J^T, J = [n, (p - centroid) x n / lever], over on-surface samples.
double smallest_information(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
                            double lever) {
  if (points.size() < 6) return 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    Eigen::Matrix<double, 6, 1> J;
    J << normals[i], (points[i] - centroid).cross(normals[i]) / lever;
    H += J * J.transpose();
  }
  H /= static_cast<double>(points.size());
  return std::max(
      0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(H, Eigen::EigenvaluesOnly).eigenvalues()(0));
}

// Sets e.on, e.tight, e.constraint and e.spread from each sample's target neighbours within the near distance.
void score_closeness(const Points& samples, const Points& target, const Eigen::Matrix4d& T, float d,
                     SurfaceEvidence& e) {
  const CellIndex index(target, kNearTrustDistances * d);
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  std::vector<int> ids;
  std::vector<float> d2;
  std::vector<Eigen::Vector3d> on_samples, on_points, on_normals;
  long near = 0, on = 0;
  for (const Point& s : samples) {
    const Point p = R * s + t;
    index.ball(p, kNearTrustDistances * d, ids, d2);
    if (d2.empty()) continue;
    ++near;
    if (*std::min_element(d2.begin(), d2.end()) > d * d) continue;
    ++on;
    on_samples.push_back(p.cast<double>());
    Eigen::Vector3d normal;
    if (!fit_normal(index, ids, d2, kNormalTrustDistances * d, kMinNormalPoints, normal)) continue;
    on_points.push_back(p.cast<double>());
    on_normals.push_back(normal);
  }
  e.on = static_cast<double>(on) / static_cast<double>(samples.size());
  e.tight = near > 0 ? static_cast<double>(on) / static_cast<double>(near) : -1.0;
  e.constraint = smallest_information(on_points, on_normals, kLeverTrustDistances * d);
  // Fewer than 4 samples on the surface span no volume: spread 0.
  e.spread = on_samples.size() < 4 ? 0.0 : principal_stds(on_samples)(0) / static_cast<double>(d);
}

}  // namespace

Points evidence_surface(const Points& cloud, float trust_distance) {
  return trust_distance > 0.f ? voxel_downsample(cloud, trust_distance) : cloud;
}

SurfaceEvidence surface_evidence(const Points& source_surface, const Eigen::Vector3f& source_viewpoint,
                                 const Points& target_surface, const Eigen::Vector3f& target_viewpoint,
                                 const Eigen::Matrix4d& T, float trust_distance) {
  SurfaceEvidence e;
  if (source_surface.empty() || target_surface.empty() || !(trust_distance > 0.f)) return e;
  const Points samples = strided_samples(source_surface);
  score_closeness(samples, target_surface, T, trust_distance, e);
  if (!plausible_viewpoint(source_surface, source_viewpoint) || !plausible_viewpoint(target_surface, target_viewpoint))
    return e;
  const float margin = kFreeSpaceMarginTrustDistances * trust_distance;
  const FreeSpace source_space(source_surface, source_viewpoint, kFreeSpaceBinDeg, margin);
  const FreeSpace target_space(target_surface, target_viewpoint, kFreeSpaceBinDeg, margin);
  e.free_space = free_space_share(source_space, target_space, samples, strided_samples(target_surface), T);
  return e;
}

}  // namespace spherenet
