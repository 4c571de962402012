// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/lrf.hpp>

#include "features/patch_kernels.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace spherenet {

namespace {

using patch_kernels::LrfSums;

void add_neighbour(LrfSums& s, double w, double qx, double qy, double qz) {
  const double wx = w * qx, wy = w * qy, wz = w * qz;
  const double terms[10] = {qx * wx, qx * wy, qy * wy, qx * wz, qy * wz, qz * wz, wx, wy, wz, w};
  for (int i = 0; i < 10; ++i) s.sum[i] += terms[i];
}

// Neighbour after neighbour, in float for the offsets and the distance and in double for the sums.
void sequential_sums(const Points& cloud, const std::vector<int>& support, const Point& keypoint, float radius,
                     LrfSums& s) {
  for (int idx : support) {
    const Eigen::Vector3f qf = cloud[static_cast<std::size_t>(idx)] - keypoint;
    const float d = qf.norm();
    if (d > radius) continue;
    add_neighbour(s, radius - d, qf.x(), qf.y(), qf.z());  // paper eq. 3: nearer points weigh more
    ++s.used;
  }
}

}  // namespace

Eigen::Vector3f lrf_z_axis(const Points& cloud, const std::vector<int>& support, const Point& keypoint, float radius,
                           LrfSummation summation) {
  // One pass accumulates the weighted covariance and the weighted first moment; the sign test
  // sum_j w_j (q_j . z) is then z . (sum_j w_j q_j), no second pass needed.
  // Only the lower triangle is accumulated: it is all SelfAdjointEigenSolver reads. Each entry is the
  // same product (w q_i) q_j a full outer product would add, so the result is bit for bit the same.
  LrfSums s;
  if (summation == LrfSummation::Sequential)
    sequential_sums(cloud, support, keypoint, radius, s);
  else if (!support.empty())
    patch_kernels::best().lrf_sums(cloud.front().data(), support.data(), support.size(), keypoint.data(), radius, s);
  const double m00 = s.sum[0], m10 = s.sum[1], m11 = s.sum[2], m20 = s.sum[3], m21 = s.sum[4], m22 = s.sum[5];
  const Eigen::Vector3d moment(s.sum[6], s.sum[7], s.sum[8]);
  const double weight_sum = s.sum[9];
  const long used = s.used;
  if (used < 3 || weight_sum <= 0.0) return Eigen::Vector3f::UnitZ();
  Eigen::Matrix3d M;
  M << m00, m10, m20, m10, m11, m21, m20, m21, m22;
  M /= weight_sum;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(M);
  Eigen::Vector3d z = solver.eigenvectors().col(0);  // eigenvalues ascending: col 0 = local normal

  // Sign: the weighted mass of the patch along z decides (continuous in the data, so it is stable
  // when the patch is resampled); a vanishing mass falls back to counting points on each side.
  const double mass = z.dot(moment);
  if (std::abs(mass) > 1e-9 * weight_sum * radius) {
    if (mass < 0.0) z = -z;
  } else {
    int above = 0, below = 0;
    for (int idx : support) {
      const Eigen::Vector3d q = (cloud[static_cast<std::size_t>(idx)] - keypoint).cast<double>();
      if (q.norm() > radius) continue;
      above += q.dot(z) > 0.0;
      below += q.dot(z) < 0.0;
    }
    if (below > above) z = -z;
  }
  return z.normalized().cast<float>();
}

Eigen::Matrix3f rotation_to_positive_z(const Eigen::Vector3f& z_in) {
  // Double precision: near the south pole 1 + c is tiny and float would lose the rotation's accuracy.
  const Eigen::Vector3d z = z_in.cast<double>().normalized();
  const double c = z.z();
  if (c > 1.0 - 1e-12) return Eigen::Matrix3f::Identity();
  if (c < -1.0 + 1e-12) return Eigen::Vector3f(1.f, -1.f, -1.f).asDiagonal();  // 180 deg about X
  // Rodrigues for the shortest arc z -> Z: v = z x Z, R = I + [v]x + [v]x^2 / (1 + c).
  const Eigen::Vector3d v = z.cross(Eigen::Vector3d::UnitZ());
  Eigen::Matrix3d vx;
  vx << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return (Eigen::Matrix3d::Identity() + vx + vx * vx / (1.0 + c)).cast<float>();
}

}  // namespace spherenet
