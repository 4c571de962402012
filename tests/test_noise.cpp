// SPDX-License-Identifier: BSD-3-Clause
// 3DMatch-noise types and the SO(3) rotation of the rotated benchmark.
#include <spherenet/eval/noise.hpp>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace spherenet;
using namespace spherenet::eval;

namespace {
Points grid_cloud(int n) {
  Points pts;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  for (int k = 0; k < n; ++k) pts.emplace_back(u(rng), u(rng), u(rng) + 3.f);
  return pts;
}
}  // namespace

TEST(Noise, NoneIsIdentityAndSeedsAreDeterministic) {
  const Points c = grid_cloud(1000);
  const Points a = apply_noise(c, {}, 1);
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_EQ(a[k], c[k]);
  NoiseConfig n1{NoiseType::Gaussian};
  const Points x = apply_noise(c, n1, 123), y = apply_noise(c, n1, 123), z = apply_noise(c, n1, 124);
  int differ = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_EQ(x[k], y[k]);
    differ += x[k] != z[k];
  }
  EXPECT_GT(differ, 900);
  EXPECT_THROW(apply_noise(c, NoiseConfig{NoiseType(5)}, 1), InputError);
  EXPECT_THROW(apply_noise(c, NoiseConfig{NoiseType(3), 1.5}, 1), InputError);
}

TEST(Noise, Type1ClippedGaussian) {
  const Points c = grid_cloud(20000);
  const Points n = apply_noise(c, NoiseConfig{NoiseType(1)}, 5);  // sigma = clip = 0.05
  double sum2 = 0, maxabs = 0;
  int at_clip = 0;
  for (std::size_t k = 0; k < c.size(); ++k)
    for (int d = 0; d < 3; ++d) {
      const double e = double(n[k][d]) - double(c[k][d]);
      sum2 += e * e;
      maxabs = std::max(maxabs, std::abs(e));
      at_clip += std::abs(e) > 0.0499;
    }
  EXPECT_LE(maxabs, 0.05 + 1e-5);
  // N(0, s^2) clipped at +-s: var = s^2 (P(|Z|<1) - 2 phi(1) + P(|Z|>1)) = 0.5161 s^2, std 0.7184 s; 31.7% clipped.
  const double sd = std::sqrt(sum2 / (3.0 * c.size()));
  EXPECT_NEAR(sd, 0.05 * 0.7184, 0.001);
  EXPECT_NEAR(at_clip / (3.0 * c.size()), 0.317, 0.02);
  // Intensity sweep: sigma 0.01 -> everything within 1 cm.
  const Points small = apply_noise(c, NoiseConfig{NoiseType(1), 0.01}, 5);
  for (std::size_t k = 0; k < c.size(); ++k) EXPECT_LE((small[k] - c[k]).cwiseAbs().maxCoeff(), 0.01f + 1e-5f);
}

TEST(Noise, Type2Uniform) {
  const Points c = grid_cloud(20000);
  const Points n = apply_noise(c, NoiseConfig{NoiseType(2)}, 9);
  double sum2 = 0, maxabs = 0;
  for (std::size_t k = 0; k < c.size(); ++k)
    for (int d = 0; d < 3; ++d) {
      const double e = double(n[k][d]) - double(c[k][d]);
      sum2 += e * e;
      maxabs = std::max(maxabs, std::abs(e));
    }
  EXPECT_LE(maxabs, 0.05 + 1e-5);
  EXPECT_GT(maxabs, 0.049);
  EXPECT_NEAR(std::sqrt(sum2 / (3.0 * c.size())), 0.05 / std::sqrt(3.0), 0.001);  // std of U(-a, a)
}

TEST(Noise, Type3DisplacesExactlyTheRatio) {
  const Points c = grid_cloud(10000);
  for (double ratio : {0.03, 0.05, 0.09}) {
    const Points n = apply_noise(c, NoiseConfig{NoiseType(3), ratio}, 11);
    ASSERT_EQ(n.size(), c.size());
    int moved = 0;
    double sum2 = 0;
    for (std::size_t k = 0; k < c.size(); ++k)
      if (n[k] != c[k]) {
        ++moved;
        sum2 += (n[k] - c[k]).squaredNorm();
      }
    EXPECT_EQ(moved, int(std::lround(ratio * 10000)));
    EXPECT_NEAR(std::sqrt(sum2 / (3.0 * moved)), 0.5, 0.06);  // N(0, 0.5^2) per coordinate
  }
}

TEST(Noise, Type4AlongTheViewingRay) {
  const Points c = grid_cloud(20000);
  const Eigen::Vector3d origin(0.5, -0.5, 0.0);
  const Points n = apply_noise(c, NoiseConfig{NoiseType(4)}, 3, origin);
  double sum = 0, sum2 = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const Eigen::Vector3d ray = (c[k].cast<double>() - origin).normalized();
    const Eigen::Vector3d e = (n[k] - c[k]).cast<double>();
    EXPECT_LT(e.cross(ray).norm(), 1e-5);  // displacement is parallel to the ray
    const double along = e.dot(ray);
    sum += along;
    sum2 += along * along;
  }
  EXPECT_NEAR(sum / c.size(), 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sum2 / c.size()), 0.05, 0.002);
}

TEST(Noise, RandomRotationIsSo3AndSeeded) {
  const Eigen::Matrix3d R = random_rotation(1), R2 = random_rotation(1), R3 = random_rotation(2);
  EXPECT_NEAR((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_EQ(R, R2);
  EXPECT_GT((R - R3).norm(), 1e-3);
  Points p{{1, 2, 3}};
  EXPECT_NEAR((rotate_points(p, R)[0].cast<double>() - R * Eigen::Vector3d(1, 2, 3)).norm(), 0.0, 1e-5);
}

TEST(Noise, RotatedGtKeepsTheOfficialErrorAndTheAlignment) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
  T_gt.topLeftCorner<3, 3>() = random_rotation(11);
  T_gt.topRightCorner<3, 1>() = Eigen::Vector3d(0.4, -0.2, 1.1);
  // An Info built like gt.info: sum over points p of J^T J with J = [I | -[p]x] (so its translation block
  // is N * I, as in every gt.info block), with translation-rotation coupling.
  Matrix6d info = Matrix6d::Zero();
  for (int k = 0; k < 50; ++k) {
    const Eigen::Vector3d p(n(rng) + 1.0, n(rng), 0.5 * n(rng));
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = Eigen::Matrix3d::Identity();
    J.rightCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;
    info += J.transpose() * J;
  }
  // An estimate that is off by a small rigid motion E (in the source frame).
  Eigen::Matrix4d E = Eigen::Matrix4d::Identity();
  E.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  E.topRightCorner<3, 1>() = Eigen::Vector3d(0.03, -0.05, 0.02);
  const Eigen::Matrix4d T_est = T_gt * E;
  const double err = official_rr_error(T_gt, T_est, info);

  const Eigen::Matrix3d Rs = random_rotation(21), Rt = random_rotation(22);
  Eigen::Matrix4d T_gt2 = T_gt;
  Matrix6d info2 = info;
  rotate_gt(Rs, Rt, T_gt2, info2);
  // The same physical estimate expressed between the rotated clouds.
  Eigen::Matrix4d Ms = Eigen::Matrix4d::Identity(), Mt = Eigen::Matrix4d::Identity();
  Ms.topLeftCorner<3, 3>() = Rs;
  Mt.topLeftCorner<3, 3>() = Rt;
  const Eigen::Matrix4d T_est2 = Mt * T_est * Ms.transpose();
  EXPECT_NEAR(official_rr_error(T_gt2, T_est2, info2), err, 1e-9 * std::max(1.0, err));
  // And the new GT maps the rotated source point onto the rotated target point.
  const Eigen::Vector3d p(0.3, 0.7, -1.2);
  const Eigen::Vector3d q = (T_gt * p.homogeneous()).head<3>();
  EXPECT_NEAR(((T_gt2 * (Rs * p).homogeneous()).head<3>() - Rt * q).norm(), 0.0, 1e-12);
  // Without adjusting Info the error would generally differ (the test can fail).
  EXPECT_GT(std::abs(official_rr_error(T_gt2, T_est2, info) - err), 1e-6);
}
