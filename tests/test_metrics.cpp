// SPDX-License-Identifier: BSD-3-Clause
// Benchmark metrics against hand-computed cases (SPHERENET_NOTES.md, "Evaluation protocol").
#include <spherenet/eval/metrics.hpp>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

using namespace spherenet;
using namespace spherenet::eval;

namespace {
Eigen::Matrix4d rt(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}
Eigen::Matrix3d rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
}  // namespace

TEST(Metrics, ResidualsAndInlierRatioUseGtSourceToTarget) {
  // T_gt moves source points by +1 m in x. Residuals are 0, 0.05, 0.2, 0.099 by construction.
  const Eigen::Matrix4d T_gt = rt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 0, 0));
  Points src{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Points dst{{1, 0, 0}, {2.05f, 0, 0}, {1, 1.2f, 0}, {1, 0, 1.099f}};
  Correspondences c{{0, 0, 0.f}, {1, 1, 0.f}, {2, 2, 0.f}, {3, 3, 0.f}};
  const auto r = correspondence_residuals(src, dst, c, T_gt);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_NEAR(r[0], 0.0, 1e-6);
  EXPECT_NEAR(r[1], 0.05, 1e-6);
  EXPECT_NEAR(r[2], 0.2, 1e-6);
  EXPECT_NEAR(r[3], 0.099, 1e-6);
  EXPECT_DOUBLE_EQ(inlier_ratio(r, 0.10), 0.75);
  EXPECT_DOUBLE_EQ(inlier_ratio(r, 0.04), 0.25);
  EXPECT_DOUBLE_EQ(inlier_ratio({}, 0.10), 0.0);
  // With the inverse transform (the wrong convention) nothing is an inlier.
  EXPECT_DOUBLE_EQ(inlier_ratio(correspondence_residuals(src, dst, c, T_gt.inverse()), 0.10), 0.0);
  Correspondences bad{{0, 7, 0.f}};
  EXPECT_THROW(correspondence_residuals(src, dst, bad, T_gt), InputError);
}

TEST(Metrics, OfficialErrorPureTranslation) {
  const Eigen::Matrix4d T_gt = rt(rz(0.3), Eigen::Vector3d(0.5, -1, 2));
  // T_est = T_gt * E with E a 0.1 m shift in x: inv(T_gt) * T_est = E.
  const Eigen::Matrix4d E = rt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0, 0));
  Matrix6d info = Matrix6d::Zero();
  info.diagonal() << 100, 100, 100, 50, 50, 50;
  const Vector6d xi = official_error_vector(T_gt, T_gt * E);
  EXPECT_NEAR(xi(0), 0.1, 1e-12);
  EXPECT_NEAR(xi.tail<5>().norm(), 0.0, 1e-12);
  EXPECT_NEAR(official_rr_error(T_gt, T_gt * E, info), 0.01, 1e-12);  // 0.1^2 * 100 / 100
  EXPECT_NEAR(official_rr_error(T_gt, T_gt, info), 0.0, 1e-15);
  Matrix6d zero = Matrix6d::Zero();
  EXPECT_THROW(official_rr_error(T_gt, T_gt, zero), InputError);
}

TEST(Metrics, OfficialErrorQuaternionSignConvention) {
  // E = Rz(0.2) with t = (0, 0, 0.12). Ordinary (Hamilton) quaternion: q_z = +sin(0.1).
  // Info couples t_z with q_z (c = 0.9):
  //   err(+q) = 0.12^2 + 2*0.9*0.12*sin(0.1) + sin(0.1)^2 = 0.045931  -> NOT registered (> 0.04)
  //   err(-q) = 0.12^2 - 2*0.9*0.12*sin(0.1) + sin(0.1)^2 = 0.002803  -> would be registered
  const Eigen::Matrix4d T_gt = rt(rz(-0.7), Eigen::Vector3d(1, 2, 3));
  const Eigen::Matrix4d E = rt(rz(0.2), Eigen::Vector3d(0, 0, 0.12));
  Matrix6d info = Matrix6d::Identity();
  info(2, 5) = info(5, 2) = 0.9;
  const Vector6d xi = official_error_vector(T_gt, T_gt * E);
  EXPECT_NEAR(xi(5), std::sin(0.1), 1e-12);
  EXPECT_NEAR(xi(2), 0.12, 1e-12);
  const double s = std::sin(0.1);
  const double expected = 0.12 * 0.12 + 2 * 0.9 * 0.12 * s + s * s;
  EXPECT_NEAR(official_rr_error(T_gt, T_gt * E, info), expected, 1e-12);
  EXPECT_NEAR(expected, 0.045931, 1e-6);
  EXPECT_GT(official_rr_error(T_gt, T_gt * E, info), 0.2 * 0.2);

  // score_pair applies the same threshold.
  PairMetrics pm;
  Points kp{{0, 0, 0}};
  score_pair(pm, kp, kp, {}, true, T_gt * E, T_gt, &info);
  EXPECT_FALSE(pm.registered);
  EXPECT_NEAR(pm.rr_error, expected, 1e-12);
}

TEST(Metrics, OfficialErrorTakesQuaternionWithNonNegativeW) {
  // Rz(-3 rad): Eigen may return w < 0 here (trace < 0 branch); the metric uses w >= 0, so
  // q = (cos 1.5, 0, 0, sin(-1.5)) and the z part is negative.
  const Eigen::Matrix4d E = rt(rz(-3.0), Eigen::Vector3d::Zero());
  const Vector6d xi = official_error_vector(Eigen::Matrix4d::Identity(), E);
  EXPECT_NEAR(xi(5), std::sin(-1.5), 1e-12);
  EXPECT_NEAR(xi(3), 0.0, 1e-12);
  EXPECT_NEAR(xi(4), 0.0, 1e-12);
}

TEST(Metrics, RotationTranslationErrorsAndKitti) {
  EXPECT_NEAR(rotation_error_deg(Eigen::Matrix3d::Identity(), rz(10.0 * M_PI / 180.0)), 10.0, 1e-9);
  EXPECT_NEAR(rotation_error_deg(rz(0.5), rz(0.5)), 0.0, 1e-6);
  EXPECT_NEAR(rotation_error_deg(Eigen::Matrix3d::Identity(), rz(M_PI)), 180.0, 1e-6);
  EXPECT_NEAR(translation_error(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(4, 5, 1)), 5.0, 1e-12);
  EXPECT_TRUE(kitti_success(1.99, 4.99));
  EXPECT_FALSE(kitti_success(2.0, 1.0));
  EXPECT_FALSE(kitti_success(0.1, 5.0));
  EXPECT_FALSE(kitti_success(-1.0, -1.0));  // not converged
}

TEST(Metrics, ScorePairUnconvergedIsAFailure) {
  PairMetrics pm;
  Points kp{{0, 0, 0}, {1, 0, 0}};
  Correspondences c{{0, 0, 0.f}, {1, 1, 0.f}};
  Matrix6d info = Matrix6d::Identity();
  score_pair(pm, kp, kp, c, false, Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity(), &info);
  EXPECT_TRUE(pm.evaluated);
  EXPECT_DOUBLE_EQ(pm.inlier_ratio, 1.0);
  EXPECT_TRUE(pm.feature_match);
  EXPECT_FALSE(pm.registered);  // identity would be "perfect", but an unconverged RANSAC has no estimate
  EXPECT_LT(pm.rre_deg, 0.0);
}

namespace {
PairMetrics make_pair(const std::string& scene, int i, int j, double ir, bool registered, bool evaluated = true) {
  PairMetrics p;
  p.scene = scene;
  p.i = i;
  p.j = j;
  p.consecutive = j - i <= 1;
  p.has_info = true;
  p.evaluated = evaluated;
  p.inlier_ratio = ir;
  p.feature_match = ir > 0.05;
  p.registered = registered;
  p.converged = registered;
  p.rre_deg = registered ? 2.0 : -1.0;
  p.rte = registered ? 0.1 : -1.0;
  return p;
}
}  // namespace

TEST(Metrics, SceneMeanVersusPooled) {
  std::vector<PairMetrics> pairs;
  // Scene A: 3 pairs, 2 feature matches; official RR pairs (non-consecutive): (0,2) ok, (0,5) failed.
  pairs.push_back(make_pair("A", 0, 1, 0.30, true));  // consecutive: only in rr_all
  pairs.push_back(make_pair("A", 0, 2, 0.10, true));
  pairs.push_back(make_pair("A", 0, 5, 0.02, false));
  // Scene B: one non-consecutive pair whose fragment is missing: a failure for FMR and RR.
  pairs.push_back(make_pair("B", 3, 9, 0.0, false, /*evaluated=*/false));
  const auto s = summarize_by_scene(pairs);
  ASSERT_EQ(s.scenes.size(), 2u);
  EXPECT_EQ(s.scenes[0], "A");
  // Pooled: FMR 2/4, IR mean over evaluated pairs (0.3+0.1+0.02)/3, RR official 1/3, RR all 2/4.
  EXPECT_DOUBLE_EQ(s.pooled.fmr, 0.5);
  EXPECT_NEAR(s.pooled.inlier_ratio, 0.42 / 3, 1e-12);
  EXPECT_EQ(s.pooled.num_rr_pairs, 3);
  EXPECT_NEAR(s.pooled.rr_official, 1.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(s.pooled.rr_all, 0.5);
  EXPECT_EQ(s.pooled.num_evaluated, 3);
  // Scene A alone: FMR 2/3, RR official 1/2; scene B: FMR 0, RR 0, IR undefined (no evaluated pair).
  EXPECT_NEAR(s.per_scene[0].fmr, 2.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(s.per_scene[0].rr_official, 0.5);
  EXPECT_DOUBLE_EQ(s.per_scene[1].fmr, 0.0);
  EXPECT_TRUE(std::isnan(s.per_scene[1].inlier_ratio));
  // Scene mean: FMR (2/3 + 0)/2, RR official (1/2 + 0)/2, IR only over scenes that have one.
  EXPECT_NEAR(s.scene_mean.fmr, 1.0 / 3, 1e-12);
  EXPECT_NEAR(s.scene_mean.rr_official, 0.25, 1e-12);
  EXPECT_NEAR(s.scene_mean.inlier_ratio, 0.14, 1e-12);
  EXPECT_NEAR(s.pooled.rre_deg, 2.0, 1e-12);
  EXPECT_NEAR(s.pooled.rte, 0.1, 1e-12);
}

TEST(Metrics, FmrCurvesFromResiduals) {
  PairMetrics a, b;
  a.evaluated = b.evaluated = true;
  a.residuals = {0.01f, 0.05f, 0.5f, 0.5f};                            // IR 0.5 at tau1 = 0.1, 0.25 at tau1 = 0.02
  b.residuals = {0.09f, 1.f, 1.f, 1.f, 1.f, 1.f, 1.f, 1.f, 1.f, 1.f};  // IR 0.1 at tau1 = 0.1
  std::vector<const PairMetrics*> v{&a, &b};
  EXPECT_DOUBLE_EQ(fmr_at(v, 0.10, 0.05), 1.0);
  EXPECT_DOUBLE_EQ(fmr_at(v, 0.10, 0.20), 0.5);
  EXPECT_DOUBLE_EQ(fmr_at(v, 0.02, 0.05), 0.5);
  EXPECT_DOUBLE_EQ(fmr_at(v, 0.001, 0.0), 0.0);
}

TEST(Metrics, WithoutInfoErrorsAverageOverKittiSuccesses) {
  // KITTI/ETH pairs have no gt.info: RR is undefined (NaN), RRE/RTE average over the KITTI successes.
  PairMetrics ok, bad;
  for (PairMetrics* p : {&ok, &bad}) p->evaluated = true, p->converged = true;
  ok.rre_deg = 1.0, ok.rte = 0.5, ok.kitti_ok = true;
  bad.rre_deg = 20.0, bad.rte = 5.0, bad.kitti_ok = false;
  const Summary s = summarize({&ok, &bad});
  EXPECT_TRUE(std::isnan(s.rr_official));
  EXPECT_TRUE(std::isnan(s.rr_all));
  EXPECT_DOUBLE_EQ(s.kitti_success, 0.5);
  EXPECT_DOUBLE_EQ(s.rre_deg, 1.0);
  EXPECT_DOUBLE_EQ(s.rte, 0.5);
}
