// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/lrf.hpp>
#include <spherenet/features/patch_extractor.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <random>

using namespace spherenet;

namespace {

// A curved, asymmetric surface patch z = f(x, y) sampled at random: a bump next to a slope, so the
// normal and the side the patch bends towards are both well defined.
Points surface_patch(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-0.35f, 0.35f);
  Points pts;
  pts.push_back(Point(0.f, 0.f, 0.f));
  while (static_cast<int>(pts.size()) < n) {
    const float x = u(rng), y = u(rng);
    const float z = 0.6f * (x * x + 0.5f * y * y) + 0.1f * x * y;
    pts.push_back(Point(x, y, z));
  }
  return pts;
}

std::vector<int> within(const Points& pts, const Point& c, float r) {
  std::vector<int> idx;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if ((pts[i] - c).norm() <= r) idx.push_back(static_cast<int>(i));
  return idx;
}

}  // namespace

TEST(Lrf, NormalOfACurvedPatchPointsToItsConcaveSide) {
  const Points pts = surface_patch(4000, 1);
  const Eigen::Vector3f z = lrf_z_axis(pts, within(pts, pts[0], 0.3f), pts[0], 0.3f);
  // The paraboloid opens towards +z: the patch mass lies above the tangent plane.
  EXPECT_GT(z.z(), 0.99f);
}

TEST(Lrf, SameAxisUnderRandomRigidMotions) {
  std::mt19937_64 rng(7);
  const Points pts = surface_patch(4000, 2);
  const Eigen::Vector3f z0 = lrf_z_axis(pts, within(pts, pts[0], 0.3f), pts[0], 0.3f);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix4d T = test::random_rigid(rng, 5.0);
    const Points moved = test::transform_points(pts, T);
    const Eigen::Vector3f z = lrf_z_axis(moved, within(moved, moved[0], 0.3f), moved[0], 0.3f);
    const Eigen::Vector3f expected = T.topLeftCorner<3, 3>().cast<float>() * z0;
    EXPECT_GT(z.dot(expected), 0.9999f) << "trial " << trial;
    // After the point transform layer both patches agree up to a rotation about z.
    const Eigen::Matrix3f R = rotation_to_positive_z(z);
    const Point q = R * (moved[5] - moved[0]);
    const Point q0 = rotation_to_positive_z(z0) * (pts[5] - pts[0]);
    EXPECT_NEAR(q.z(), q0.z(), 1e-4f);
    EXPECT_NEAR(q.head<2>().norm(), q0.head<2>().norm(), 1e-4f);
  }
}

TEST(Lrf, SignIsStableUnderResampling) {
  // Independent random samplings of the same surface with noise give the same orientation.
  int agree = 0;
  const int trials = 30;
  std::mt19937_64 noise_rng(3);
  std::normal_distribution<float> noise(0.f, 0.003f);
  for (int s = 0; s < trials; ++s) {
    Points pts = surface_patch(1500, 100 + s);
    for (std::size_t i = 1; i < pts.size(); ++i) pts[i] += Point(noise(noise_rng), noise(noise_rng), noise(noise_rng));
    const Eigen::Vector3f z = lrf_z_axis(pts, within(pts, pts[0], 0.3f), pts[0], 0.3f);
    agree += z.z() > 0.f;
  }
  EXPECT_EQ(agree, trials);
}

TEST(Lrf, RotationToPositiveZHandlesBothPoles) {
  std::mt19937_64 rng(11);
  std::normal_distribution<float> n(0.f, 1.f);
  std::vector<Eigen::Vector3f> axes = {Eigen::Vector3f::UnitZ(), -Eigen::Vector3f::UnitZ(),
                                       Eigen::Vector3f(1e-5f, 0.f, -1.f).normalized(), Eigen::Vector3f::UnitX()};
  for (int i = 0; i < 50; ++i) axes.push_back(Eigen::Vector3f(n(rng), n(rng), n(rng)).normalized());
  for (const auto& z : axes) {
    const Eigen::Matrix3f R = rotation_to_positive_z(z);
    EXPECT_NEAR((R * z - Eigen::Vector3f::UnitZ()).norm(), 0.f, 1e-5f) << z.transpose();
    EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3f::Identity()).norm(), 0.f, 1e-5f);
    EXPECT_NEAR(R.determinant(), 1.f, 1e-5f);
  }
}

TEST(Lrf, DegenerateSupportFallsBackToZ) {
  const Points pts = {Point(0, 0, 0), Point(0.1f, 0, 0)};
  EXPECT_EQ(lrf_z_axis(pts, {0, 1}, pts[0], 0.3f), Eigen::Vector3f::UnitZ());
}
