// SPDX-License-Identifier: BSD-3-Clause
// Point-to-plane ICP: its fine stage on a thin overlap of a curved surface, and the residual it reports.
#include <spherenet/registration/icp.hpp>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

using namespace spherenet;

namespace {

// A curved surface on a 5 mm grid, the part with x in [x0, x1), with N(0, sigma) noise.
Points curved_strip(float x0, float x1, float sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, sigma);
  Points out;
  for (float x = -1.f; x < 1.f; x += 0.005f)
    for (float y = -1.f; y < 1.f; y += 0.005f)
      if (x >= x0 && x < x1)
        out.emplace_back(x + noise(rng), y + noise(rng),
                         0.4f * std::sin(2.f * x) * std::cos(1.5f * y) + 0.3f * x * x + noise(rng));
  return out;
}

double rotation_deg(const Eigen::Matrix4d& T) {
  return Eigen::AngleAxisd(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).angle() * 180.0 / M_PI;
}

}  // namespace

TEST(Icp, FineStageHoldsTheTruePoseOfAThinOverlap) {
  // Two scans of one curved surface that overlap over a 10 cm strip, started at the true pose (identity).
  const Points scan0 = curved_strip(-1.f, 0.05f, 0.f, 1), scan1 = curved_strip(-0.05f, 1.f, 0.f, 2);
  const IcpConfig both;  // the defaults at R = 0.3 m: voxel 2.5 cm, gate 5 cm, then 2.5 cm
  IcpConfig wide = both;
  wide.fine_stage = false;
  const IcpCloud source(scan1, both), target(scan0, both);
  const IcpResult coarse = refine_icp(source, target, Eigen::Matrix4d::Identity(), wide);
  const IcpResult fine = refine_icp(source, target, Eigen::Matrix4d::Identity(), both);
  ASSERT_TRUE(coarse.converged);
  ASSERT_TRUE(fine.converged);
  // The wide gate pairs points past the border of the overlap, and they turn the pose (0.14 deg here).
  EXPECT_GT(rotation_deg(coarse.T_target_source), 0.08);
  EXPECT_LT(rotation_deg(fine.T_target_source), 0.5 * rotation_deg(coarse.T_target_source));
  // The residual is of the correspondences within the last gate, not of the scans' other parts.
  EXPECT_GT(coarse.rmse, 0.0);
  EXPECT_LT(coarse.rmse, wide.max_correspondence_distance);
  EXPECT_LT(fine.rmse, both.voxel_size);
  EXPECT_NEAR(fine.fitness, fine.rmse * fine.rmse, 1e-12);
}
