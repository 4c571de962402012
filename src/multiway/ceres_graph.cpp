// SPDX-License-Identifier: BSD-3-Clause
#include "multiway/ceres_graph.hpp"

#include <ceres/ceres.h>

#include <cmath>
#include <map>

namespace spherenet {
namespace {

// The error pose D = (T_map_i^-1 T_map_j) T_i_j^-1 acts on the points of scan i's frame that the edge put
// there; for small errors D q ~ q + w x q + v, the model information_matrix() is built for. Quaternions are
// Eigen's (x, y, z, w) layout, kept unit by EigenQuaternionManifold.
class EdgeCost {
 public:
  EdgeCost(const Eigen::Matrix4d& T_i_j, const Matrix6d& sqrt_information)
      : q_measured_(Eigen::Matrix3d(T_i_j.topLeftCorner<3, 3>())),
        t_measured_(T_i_j.topRightCorner<3, 1>()),
        sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* q_i, const T* t_i, const T* q_j, const T* t_j, T* residual) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Eigen::Quaternion<T>> Q_i(q_i), Q_j(q_j);
    const Eigen::Map<const Vec3> T_i(t_i), T_j(t_j);
    const Eigen::Quaternion<T> q_predicted = Q_i.conjugate() * Q_j;
    const Vec3 t_predicted = Q_i.conjugate() * (T_j - T_i);
    Eigen::Quaternion<T> q_error = q_predicted * q_measured_.template cast<T>().conjugate();
    if (q_error.w() < T(0)) q_error.coeffs() = -q_error.coeffs();  // the short way round
    const Vec3 t_error = t_predicted - q_error * t_measured_.template cast<T>();
    Eigen::Matrix<T, 6, 1> error;
    error << T(2) * q_error.vec(), t_error;  // (w, v) to first order
    Eigen::Map<Eigen::Matrix<T, 6, 1>> out(residual);
    out = sqrt_information_.template cast<T>() * error;
    return true;
  }

 private:
  Eigen::Quaterniond q_measured_;
  Eigen::Vector3d t_measured_;
  Matrix6d sqrt_information_;
};

// L^T with L L^T = information, so that |L^T e|^2 = e^T information e. A planar overlap leaves a direction
// without information; a tiny ridge keeps the factorisation defined without weighting that direction.
Matrix6d whitening(const Matrix6d& information) {
  const double ridge = 1e-9 * std::max(information.trace(), 1.0);
  const Eigen::LLT<Matrix6d> llt(information + ridge * Matrix6d::Identity());
  return llt.matrixL().transpose();
}

struct PoseBlock {
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
};

}  // namespace

void optimise_poses(const std::vector<GraphEdge>& edges, const std::vector<int>& fixed, const PoseGraphConfig& config,
                    PoseList& poses) {
  ceres::Problem problem;
  std::map<int, PoseBlock> blocks;  // ordered: parameter blocks are added in scan order, run after run
  const auto block_of = [&](int scan) -> PoseBlock& {
    auto [it, added] = blocks.try_emplace(scan);
    if (added) {
      it->second.q = Eigen::Quaterniond(Eigen::Matrix3d(poses[scan].topLeftCorner<3, 3>())).normalized();
      it->second.t = poses[scan].topRightCorner<3, 1>();
      problem.AddParameterBlock(it->second.q.coeffs().data(), 4, new ceres::EigenQuaternionManifold);
      problem.AddParameterBlock(it->second.t.data(), 3);
    }
    return it->second;
  };
  for (const GraphEdge& e : edges) {
    if (e.status != EdgeStatus::Kept) continue;
    PoseBlock& a = block_of(e.i);
    PoseBlock& b = block_of(e.j);
    auto* cost =
        new ceres::AutoDiffCostFunction<EdgeCost, 6, 4, 3, 4, 3>(new EdgeCost(e.T_i_j, whitening(e.information)));
    // The loss acts on the squared whitened norm, the sum over inliers of (displacement / trust distance)^2:
    // its width in the rms displacement is huber_width trust distances.
    auto* loss =
        new ceres::HuberLoss(config.huber_width * std::sqrt(std::max(1, e.refined ? e.refined_points : e.num_inliers)));
    problem.AddResidualBlock(cost, loss, a.q.coeffs().data(), a.t.data(), b.q.coeffs().data(), b.t.data());
  }
  for (int scan : fixed) {
    auto it = blocks.find(scan);
    if (it == blocks.end()) continue;
    problem.SetParameterBlockConstant(it->second.q.coeffs().data());
    problem.SetParameterBlockConstant(it->second.t.data());
  }
  if (blocks.empty()) return;
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = config.max_iterations;
  options.num_threads = 1;  // the same poses on every machine and thread count
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  for (const auto& [scan, block] : blocks) {
    poses[scan].setIdentity();
    poses[scan].topLeftCorner<3, 3>() = block.q.normalized().toRotationMatrix();
    poses[scan].topRightCorner<3, 1>() = block.t;
  }
}

}  // namespace spherenet
