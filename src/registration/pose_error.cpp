// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/pose_error.hpp>

#include <algorithm>
#include <cmath>

namespace spherenet {

double rotation_error_deg(const Eigen::Matrix3d& R_gt, const Eigen::Matrix3d& R_est) {
  const double c = std::clamp(((R_est.transpose() * R_gt).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

double translation_error(const Eigen::Vector3d& t_gt, const Eigen::Vector3d& t_est) { return (t_est - t_gt).norm(); }

}  // namespace spherenet
