// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/local_normal.hpp>

#include <Eigen/Eigenvalues>

namespace spherenet {

Eigen::Matrix3d scatter_matrix(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  if (points.empty()) return scatter;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& q : points) mean += q;
  mean /= static_cast<double>(points.size());
  for (const auto& q : points) scatter += (q - mean) * (q - mean).transpose();
  return scatter;
}

Eigen::Vector3d principal_stds(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 3) return Eigen::Vector3d::Zero();
  const Eigen::Matrix3d cov = scatter_matrix(points) / static_cast<double>(points.size());
  const Eigen::Vector3d values =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly).eigenvalues();
  return values.cwiseMax(0.0).cwiseSqrt();
}

bool fit_normal(const CellIndex& index, const std::vector<int>& ids, const std::vector<float>& d2, float radius,
                std::size_t min_points, Eigen::Vector3d& normal) {
  std::vector<Eigen::Vector3d> near;
  for (std::size_t k = 0; k < ids.size(); ++k)
    if (d2[k] <= radius * radius) near.push_back(index.sorted()[static_cast<std::size_t>(ids[k])].cast<double>());
  if (near.size() < min_points) return false;
  normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter_matrix(near)).eigenvectors().col(0);
  return true;
}

}  // namespace spherenet
