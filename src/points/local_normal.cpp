// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/local_normal.hpp>

#include <Eigen/Eigenvalues>

namespace spherenet {

bool fit_normal(const CellIndex& index, const std::vector<int>& ids, const std::vector<float>& d2, float radius,
                std::size_t min_points, Eigen::Vector3d& normal) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> near;
  for (std::size_t k = 0; k < ids.size(); ++k)
    if (d2[k] <= radius * radius) near.push_back(index.sorted()[static_cast<std::size_t>(ids[k])].cast<double>());
  if (near.size() < min_points) return false;
  for (const auto& q : near) mean += q;
  mean /= static_cast<double>(near.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& q : near) cov += (q - mean) * (q - mean).transpose();
  normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  return true;
}

}  // namespace spherenet
