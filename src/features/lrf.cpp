// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/lrf.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace spherenet {

namespace {

// Neighbours are read in blocks: first the float part (offsets, distances, weights) into a small
// buffer, then the double sums. Split this way the sums keep their registers (in one loop the SSE2
// register file spilled them, and every add went through memory); the operations and their order are
// exactly those of a single loop, so the result is bit for bit the same.
constexpr int kBlock = 64;

struct LrfSums {
  double m00 = 0.0, m10 = 0.0, m11 = 0.0, m20 = 0.0, m21 = 0.0, m22 = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
  double weight_sum = 0.0;
  int used = 0;
};

inline void add_neighbour(LrfSums& s, double w, double qx, double qy, double qz) {
  const double wx = w * qx, wy = w * qy, wz = w * qz;
  s.m00 += qx * wx;
  s.m10 += qx * wy;
  s.m11 += qy * wy;
  s.m20 += qx * wz;
  s.m21 += qy * wz;
  s.m22 += qz * wz;
  s.moment.x() += wx;
  s.moment.y() += wy;
  s.moment.z() += wz;
  s.weight_sum += w;
}

// The same sums over four interleaved lanes (the compiler keeps them in vector registers), added into
// s at the end of the block. Padding entries have w = 0 and add exact zeros.
constexpr int kLanes = 4;
void add_block_in_lanes(LrfSums& s, int kept, float* w_f, float* qx_f, float* qy_f, float* qz_f) {
  const int padded = (kept + kLanes - 1) / kLanes * kLanes;
  for (int k = kept; k < padded; ++k) w_f[k] = qx_f[k] = qy_f[k] = qz_f[k] = 0.f;
  double a[10][kLanes] = {};
  for (int k = 0; k < padded; k += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const double w = w_f[k + l], qx = qx_f[k + l], qy = qy_f[k + l], qz = qz_f[k + l];
      const double wx = w * qx, wy = w * qy, wz = w * qz;
      a[0][l] += qx * wx;
      a[1][l] += qx * wy;
      a[2][l] += qy * wy;
      a[3][l] += qx * wz;
      a[4][l] += qy * wz;
      a[5][l] += qz * wz;
      a[6][l] += wx;
      a[7][l] += wy;
      a[8][l] += wz;
      a[9][l] += w;
    }
  double t[10];
  for (int i = 0; i < 10; ++i) t[i] = (a[i][0] + a[i][1]) + (a[i][2] + a[i][3]);
  s.m00 += t[0];
  s.m10 += t[1];
  s.m11 += t[2];
  s.m20 += t[3];
  s.m21 += t[4];
  s.m22 += t[5];
  s.moment += Eigen::Vector3d(t[6], t[7], t[8]);
  s.weight_sum += t[9];
}

}  // namespace

Eigen::Vector3f lrf_z_axis(const Points& cloud, const std::vector<int>& support, const Point& keypoint, float radius,
                           LrfSummation summation) {
  // One pass accumulates the weighted covariance and the weighted first moment; the sign test
  // sum_j w_j (q_j . z) is then z . (sum_j w_j q_j), no second pass needed.
  // Only the lower triangle is accumulated: it is all SelfAdjointEigenSolver reads. Each entry is the
  // same product (w q_i) q_j a full outer product would add, so the result is bit for bit the same.
  LrfSums s;
  float qx_f[kBlock + kLanes], qy_f[kBlock + kLanes], qz_f[kBlock + kLanes], w_f[kBlock + kLanes];
  const std::size_t n = support.size();
  for (std::size_t first = 0; first < n; first += kBlock) {
    const int count = static_cast<int>(std::min<std::size_t>(kBlock, n - first));
    int kept = 0;
    for (int k = 0; k < count; ++k) {
      const Eigen::Vector3f qf =
          cloud[static_cast<std::size_t>(support[first + static_cast<std::size_t>(k)])] - keypoint;
      const float d = qf.norm();
      if (d > radius) continue;
      qx_f[kept] = qf.x();
      qy_f[kept] = qf.y();
      qz_f[kept] = qf.z();
      w_f[kept] = radius - d;  // paper eq. 3: nearer points weigh more
      ++kept;
    }
    if (summation == LrfSummation::Sequential) {
      for (int k = 0; k < kept; ++k) add_neighbour(s, w_f[k], qx_f[k], qy_f[k], qz_f[k]);
    } else {
      add_block_in_lanes(s, kept, w_f, qx_f, qy_f, qz_f);
    }
    s.used += kept;
  }
  const double m00 = s.m00, m10 = s.m10, m11 = s.m11, m20 = s.m20, m21 = s.m21, m22 = s.m22;
  const Eigen::Vector3d& moment = s.moment;
  const double weight_sum = s.weight_sum;
  const int used = s.used;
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
