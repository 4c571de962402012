// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/ransac.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <Eigen/Geometry>
#include <random>

using namespace spherenet;

namespace {

struct Synthetic {
  Points source, target;
  Correspondences corr;
  Eigen::Matrix4d T;
};

// n correspondences, a fraction `inlier_share` consistent with T (plus 5 mm noise), the rest random.
Synthetic make(int n, double inlier_share, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Synthetic s;
  s.T = test::random_rigid(rng, 2.0);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  std::normal_distribution<float> noise(0.f, 0.005f);
  const Eigen::Matrix3f R = s.T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = s.T.topRightCorner<3, 1>().cast<float>();
  const int inliers = static_cast<int>(n * inlier_share);
  for (int i = 0; i < n; ++i) {
    const Point p(u(rng), u(rng), u(rng));
    s.source.push_back(p);
    if (i < inliers)
      s.target.push_back(R * p + t + Point(noise(rng), noise(rng), noise(rng)));
    else
      s.target.push_back(Point(u(rng), u(rng), u(rng)) + t);
    s.corr.push_back({i, i, 0.f});
  }
  return s;
}

double rotation_error_deg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d d = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI;
}

}  // namespace

TEST(Ransac, RecoversAKnownTransformWithNinetyPercentOutliers) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Synthetic s = make(2000, 0.10, seed);
    const RansacResult r = estimate_rigid_ransac(s.source, s.target, s.corr, RansacConfig{}, seed);
    ASSERT_TRUE(r.converged);
    EXPECT_LT(rotation_error_deg(r.T_target_source, s.T), 0.5);
    EXPECT_LT((r.T_target_source.topRightCorner<3, 1>() - s.T.topRightCorner<3, 1>()).norm(), 0.01);
    // Nearly all true inliers found, few outliers accepted by chance.
    EXPECT_GE(r.inliers.size(), 190u);
    EXPECT_LE(r.inliers.size(), 215u);
  }
}

TEST(Ransac, SameSeedSameResult) {
  const Synthetic s = make(1000, 0.2, 5);
  const RansacConfig cfg;
  const auto a = estimate_rigid_ransac(s.source, s.target, s.corr, cfg, 77);
  const auto b = estimate_rigid_ransac(s.source, s.target, s.corr, cfg, 77);
  EXPECT_EQ(a.T_target_source, b.T_target_source);
  EXPECT_EQ(a.inliers, b.inliers);
}

TEST(Ransac, TooFewCorrespondencesIsNotAResult) {
  const Synthetic s = make(2, 1.0, 1);
  const auto r = estimate_rigid_ransac(s.source, s.target, s.corr);
  EXPECT_FALSE(r.converged);
}

TEST(Ransac, FitRigidIsExactOnNoiseFreePairs) {
  std::mt19937_64 rng(9);
  const Eigen::Matrix4d T = test::random_rigid(rng, 3.0);
  Points src = {Point(0, 0, 0), Point(1, 0, 0), Point(0, 1, 0), Point(0, 0, 1), Point(1, 2, 3)};
  const Points dst = test::transform_points(src, T);
  EXPECT_LT((fit_rigid(src, dst) - T).norm(), 1e-5);
}

// min_sample_distance replaces PCL's degenerate-sample rule (every pair of a sample farther apart than the
// mean principal std of all source points, ~1.2 m in this 4 m scene): true matches packed into a 0.3 m
// overlap are sampled together and give the model; coincident samples are still refused.
TEST(Ransac, MinSampleDistanceSamplesInliersOfASmallOverlap) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> scene(0.f, 4.f), patch(0.f, 0.3f);
  const Eigen::Matrix3f R = Eigen::AngleAxisf(0.4f, Eigen::Vector3f(0.3f, 1.f, 0.2f).normalized()).toRotationMatrix();
  const Eigen::Vector3f t(0.5f, -0.2f, 0.3f);
  Points src, dst;
  Correspondences corr;
  for (int i = 0; i < 600; ++i) {
    const bool inlier = i < 60;  // 10% inliers, all inside one 0.3 m cube
    const Point s = inlier ? Point(1.f + patch(rng), 2.f + patch(rng), 1.5f + patch(rng))
                           : Point(scene(rng), scene(rng), scene(rng));
    src.push_back(s);
    dst.push_back(inlier ? Point(R * s + t) : Point(scene(rng), scene(rng), scene(rng)));
    corr.push_back({i, i, 0.f});
  }
  RansacConfig own_rule;
  own_rule.max_iterations = 20000;
  own_rule.refine = false;  // the sampling alone
  own_rule.min_sample_distance = 0.05f;
  const RansacResult r = estimate_rigid_ransac(src, dst, corr, own_rule, 5);
  ASSERT_TRUE(r.converged);
  EXPECT_GE(r.inliers.size(), 55u);
  EXPECT_LT((r.T_target_source.topLeftCorner<3, 3>().cast<float>() - R).norm(), 0.02f);
  EXPECT_EQ(r.T_target_source, estimate_rigid_ransac(src, dst, corr, own_rule, 5).T_target_source);  // seeded
  // All sources at one point: no sample passes the rule, so there is no model.
  const Points same(600, Point(1.f, 1.f, 1.f));
  EXPECT_FALSE(estimate_rigid_ransac(same, dst, corr, own_rule, 5).converged);
}
