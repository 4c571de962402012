// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/edge_information.hpp>

namespace spherenet {

Matrix6d information_matrix(const PointsD& points_i, double trust_distance) {
  // J = [-[q]x  I]; J^T J = [[ [q]x^T [q]x, [q]x ], [ -[q]x, I ]] since [q]x^T = -[q]x.
  Matrix6d info = Matrix6d::Zero();
  for (const Eigen::Vector3d& q : points_i) {
    Eigen::Matrix<double, 3, 6> J;
    J << 0.0, q.z(), -q.y(), 1.0, 0.0, 0.0,  //
        -q.z(), 0.0, q.x(), 0.0, 1.0, 0.0,   //
        q.y(), -q.x(), 0.0, 0.0, 0.0, 1.0;
    info.noalias() += J.transpose() * J;
  }
  return info / (trust_distance * trust_distance);
}

}  // namespace spherenet
