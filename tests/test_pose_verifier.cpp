// SPDX-License-Identifier: BSD-3-Clause
// Cloud-level hypothesis verification (pose_verifier.hpp, RegistrarConfig::verify): the distinct-pose pool,
// the surface-overlap score, the structure filter, and the Registrar choosing the pose with more surface
// overlap over a wrong one with more correspondence inliers.
#include <spherenet/registration/mac_estimator.hpp>
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/registrar.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <Eigen/Geometry>
#include <random>

using namespace spherenet;
using spherenet::test::transform_point;
using spherenet::test::yaw_motion;

namespace {

constexpr float kThreshold = 0.05f;

Points transformed(const Points& pts, const Eigen::Matrix4d& T) {
  Points out;
  for (const Point& p : pts) out.push_back(transform_point(T, p));
  return out;
}

// A cluttered scene: points on the surfaces of `n` random boxes (10-40 cm) in a 3 x 3 x 1 m volume, ~1 cm
// apart, so that every point has a non-planar neighbourhood at box edges and a surface elsewhere.
Points boxes(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> where(-1.5f, 1.5f), size(0.1f, 0.4f), u(0.f, 1.f);
  Points pts;
  for (int b = 0; b < n; ++b) {
    const Point c(where(rng), where(rng), where(rng) / 3.f);
    const Point e(size(rng), size(rng), size(rng));
    const int samples = static_cast<int>(2e4f * (e.x() * e.y() + e.y() * e.z() + e.x() * e.z()));
    for (int k = 0; k < samples; ++k) {
      Point p(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f);
      const int axis = k % 3;
      p(axis) = (k / 3) % 2 ? 0.5f : -0.5f;  // on a face
      pts.push_back(c + p.cwiseProduct(e));
    }
  }
  return pts;
}

// Source keypoints on the source cloud. Correspondences: `n_true` agree with T_true, `n_wrong` with
// T_wrong, `n_out` are random; descriptor rows are shared random unit vectors, so the mutual matches are
// exactly (i, i).
struct TwoMotions {
  Points cloud_source, cloud_target;
  Features source, target;
  Eigen::Matrix4d T_true, T_wrong;
};

TwoMotions two_motions(int n_true, int n_wrong, int n_out, std::uint64_t seed) {
  TwoMotions s;
  s.T_true = yaw_motion(30.0, {0.4, -0.2, 0.1});
  s.T_wrong = yaw_motion(200.0, {2.5, 1.0, 0.0});  // lays the source mostly beside the target
  s.cloud_source = boxes(12, seed);
  s.cloud_target = transformed(s.cloud_source, s.T_true);
  std::mt19937_64 rng(seed + 1);
  std::uniform_int_distribution<std::size_t> pick(0, s.cloud_source.size() - 1);
  std::uniform_real_distribution<float> box(-2.f, 2.f);
  std::normal_distribution<float> noise(0.f, 0.005f), g(0.f, 1.f);
  const int n = n_true + n_wrong + n_out;
  for (int i = 0; i < n; ++i) {
    const Point p = s.cloud_source[pick(rng)];
    s.source.keypoints.push_back(p);
    const Point noisy(noise(rng), noise(rng), noise(rng));
    if (i < n_true)
      s.target.keypoints.push_back(transform_point(s.T_true, p) + noisy);
    else if (i < n_true + n_wrong)
      s.target.keypoints.push_back(transform_point(s.T_wrong, p) + noisy);
    else
      s.target.keypoints.push_back(Point(box(rng), box(rng), box(rng)));
  }
  s.source.descriptors.resize(n, 32);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 32; ++k) s.source.descriptors(i, k) = g(rng);
    s.source.descriptors.row(i).normalize();
  }
  s.target.descriptors = s.source.descriptors;
  return s;
}

bool close_to(const Eigen::Matrix4d& est, const Eigen::Matrix4d& T) {
  const Eigen::Matrix3d d = est.topLeftCorner<3, 3>().transpose() * T.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI < 1.0 &&
         (est.topRightCorner<3, 1>() - T.topRightCorner<3, 1>()).norm() < 0.02;
}

RegistrarConfig config(EstimatorKind kind, int top_k, int threads = 1) {
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;  // no model; align(Features) only matches and estimates
  rc.estimator = kind;
  rc.num_threads = threads;
  rc.verify.top_k = top_k;
  rc.free_space.top_k = 0;  // the count alone when the verification is off (test_free_space covers the re-ranking)
  return rc;
}

}  // namespace

TEST(PoseVerifier, PoolKeepsTheBestDistinctPoses) {
  PosePool pool(2, 5.0, 0.10);
  const Eigen::Matrix4d a = yaw_motion(0, {0, 0, 0}), a2 = yaw_motion(2, {0.03, 0, 0}), b = yaw_motion(90, {1, 0, 0}),
                        c = yaw_motion(180, {0, 2, 0});
  pool.add(a, 10);
  pool.add(a2, 12);  // same cluster as a, better: replaces it
  ASSERT_EQ(pool.sorted().size(), 1u);
  EXPECT_EQ(pool.sorted()[0].inliers, 12);
  EXPECT_EQ(pool.sorted()[0].T, a2);
  pool.add(b, 5);
  EXPECT_EQ(pool.entry_count(), 5);
  pool.add(c, 5);  // ties the weakest: does not enter
  pool.add(c, 7);  // evicts b
  const std::vector<PoseCandidate> kept = pool.sorted();
  ASSERT_EQ(kept.size(), 2u);
  EXPECT_EQ(kept[0].T, a2);
  EXPECT_EQ(kept[1].T, c);
  EXPECT_EQ(kept[1].inliers, 7);
  pool.add(a, 11);  // worse than its cluster's pose: nothing changes
  EXPECT_EQ(pool.sorted()[0].T, a2);
  PosePool off(0);
  off.add(a, 100);
  EXPECT_TRUE(off.sorted().empty());
}

TEST(PoseVerifier, EstimatorsKeepTheirBestDistinctHypotheses) {
  // Both motions of the two-motion pair are among RANSAC's and MAC's kept hypotheses, most inliers first;
  // without keep_hypotheses nothing is kept and the result is unchanged.
  const TwoMotions s = two_motions(40, 60, 200, 11);
  Correspondences corr;
  for (int i = 0; i < static_cast<int>(s.source.keypoints.size()); ++i) corr.push_back({i, i, 0.5f});
  RansacConfig rc;
  rc.keep_hypotheses = 10;
  const RansacResult sac = estimate_rigid_ransac(s.source.keypoints, s.target.keypoints, corr, rc, 7);
  MacConfig mc;
  mc.keep_hypotheses = 10;
  const MacResult mac = estimate_rigid_mac(s.source.keypoints, s.target.keypoints, corr, kThreshold, mc, 1);
  for (const std::vector<PoseCandidate>* hyp : {&sac.hypotheses, &mac.hypotheses}) {
    ASSERT_GE(hyp->size(), 2u);
    EXPECT_LE(hyp->size(), 10u);
    for (std::size_t k = 1; k < hyp->size(); ++k) EXPECT_GE((*hyp)[k - 1].inliers, (*hyp)[k].inliers);
    bool wrong = false, right = false;
    for (const PoseCandidate& h : *hyp) {
      Eigen::Matrix4d T = h.T;
      refine_on_inliers(s.source.keypoints, s.target.keypoints, corr, kThreshold, 10, T);
      wrong |= close_to(T, s.T_wrong);
      right |= close_to(T, s.T_true);
    }
    EXPECT_TRUE(wrong);
    EXPECT_TRUE(right);
  }
  const RansacResult plain = estimate_rigid_ransac(s.source.keypoints, s.target.keypoints, corr, RansacConfig{}, 7);
  EXPECT_TRUE(plain.hypotheses.empty());
  EXPECT_EQ(plain.T_target_source, sac.T_target_source);
  const MacResult plain2 = estimate_rigid_mac(s.source.keypoints, s.target.keypoints, corr, kThreshold, {}, 1);
  EXPECT_TRUE(plain2.hypotheses.empty());
  EXPECT_EQ(plain2.T_target_source, mac.T_target_source);
}

TEST(PoseVerifier, SurfaceOverlapMeasuresTheShareOnTheTarget) {
  const Points cloud = boxes(10, 3);
  const Eigen::Matrix4d T = yaw_motion(40, {0.3, 0.1, 0});
  VerifyConfig vc;
  vc.min_variation = 0.f;  // every surface point
  const Points src = verification_surface(cloud, vc, kThreshold);
  const Points dst = verification_surface(transformed(cloud, T), vc, kThreshold);
  ASSERT_GT(src.size(), 500u);
  const SurfaceOverlap ov(src, dst, kThreshold, 3000);
  EXPECT_EQ(ov.num_samples(), std::min<int>(3000, static_cast<int>(src.size())));
  EXPECT_GT(ov.fraction(T), 0.97);
  EXPECT_LT(ov.fraction(yaw_motion(40, {20.0, 0, 0})), 0.01);  // laid far beside the target
  EXPECT_LT(ov.fraction(yaw_motion(200, {2.5, 1.0, 0})), 0.5 * ov.fraction(T));
  const SurfaceOverlap empty(src, Points(), kThreshold);
  EXPECT_EQ(empty.fraction(T), 0.0);
  EXPECT_THROW(SurfaceOverlap(src, dst, 0.f), InputError);
}

TEST(PoseVerifier, ScoreModesAndSupportCounts) {
  // A: more inliers, laid beside the target; B: fewer inliers, on the target.
  const Points cloud = boxes(10, 3);
  VerifyConfig vc;
  vc.min_variation = 0.f;
  const Points surface = verification_surface(cloud, vc, kThreshold);
  const SurfaceOverlap ov(surface, surface, kThreshold);
  const Eigen::Matrix4d far = yaw_motion(0, {20.0, 0, 0}), on = Eigen::Matrix4d::Identity();
  const std::vector<PoseCandidate> both = {{far, 60}, {on, 40}};
  std::vector<PoseCandidate> c = both;
  EXPECT_EQ(choose_by_overlap(c, ov, 0.25), 1);  // overlap x inliers
  EXPECT_GT(c[1].overlap, 0.97);
  EXPECT_LT(c[0].overlap, 0.01);
  c = both;
  EXPECT_EQ(choose_by_overlap(c, ov, 0.25, true), 1);  // overlap alone
  c = both;
  EXPECT_EQ(choose_by_overlap(c, ov, 0.25, false, true), 0);  // inliers alone
  const std::vector<int> support = {10, 50};                  // e.g. counted over a candidate list
  c = both;
  EXPECT_EQ(choose_by_overlap(c, ov, 0.25, false, true, &support), 1);
  c = both;
  EXPECT_EQ(choose_by_overlap(c, ov, 0.9), 0);  // B has under 90% of A's inliers: out
  c = both;
  const std::vector<int> wrong_size = {1};
  EXPECT_THROW(choose_by_overlap(c, ov, 0.25, false, false, &wrong_size), std::invalid_argument);
  std::vector<PoseCandidate> none;
  EXPECT_EQ(choose_by_overlap(none, ov, 0.25), -1);
}

TEST(PoseVerifier, StructureFilterDropsPlanes) {
  // A 2 x 2 m plane (1 cm grid) and a 30 cm cube of clutter above it: with min_variation only the clutter
  // survives.
  Points pts;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 200; ++j) pts.emplace_back(0.01f * i - 1.f, 0.01f * j - 1.f, 0.f);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(-0.15f, 0.15f);
  for (int k = 0; k < 20000; ++k) pts.push_back(Point(u(rng), u(rng), 1.f + u(rng)));
  VerifyConfig vc;
  vc.min_variation = 0.f;
  const std::size_t all = verification_surface(pts, vc, kThreshold).size();
  vc.min_variation = 0.04f;
  const Points kept = verification_surface(pts, vc, kThreshold);
  ASSERT_FALSE(kept.empty());
  EXPECT_LT(kept.size(), all / 4);
  for (const Point& p : kept) EXPECT_GT(p.z(), 0.5f) << p.transpose();
}

TEST(PoseVerifier, RegistrarPrefersTheSurfaceOverlapOverMoreInliers) {
  // 60 correspondences agree with a wrong motion, 40 with the true one, 200 are random: by the inlier
  // count every estimator keeps the wrong motion; the true one lays the source surface onto the target.
  TwoMotions s = two_motions(40, 60, 200, 11);
  for (EstimatorKind kind : {EstimatorKind::Ransac, EstimatorKind::Mac}) {
    const Registrar off(config(kind, 0));
    const RegistrationResult r0 = off.align(s.source, s.target);
    ASSERT_TRUE(r0.converged) << to_string(kind);
    EXPECT_TRUE(close_to(r0.T_target_source, s.T_wrong)) << to_string(kind);  // the count picks the wrong one
    EXPECT_EQ(r0.diagnostics.verification.candidates, 0);
    EXPECT_EQ(r0.times.verify, 0.0);

    const Registrar on(config(kind, 10));
    s.source.surface = on.verification_surface(s.cloud_source);
    s.target.surface = on.verification_surface(s.cloud_target);
    const RegistrationResult r = on.align(s.source, s.target);
    ASSERT_TRUE(r.converged) << to_string(kind);
    EXPECT_TRUE(close_to(r.T_target_source, s.T_true)) << to_string(kind);
    EXPECT_TRUE(r.diagnostics.verification.changed);
    EXPECT_GE(r.diagnostics.verification.candidates, 2);
    EXPECT_GT(r.diagnostics.verification.overlap, 0.9);
    EXPECT_GE(r.num_inliers, 38);
    EXPECT_LE(r.num_inliers, 42);
    EXPECT_EQ(r.inliers.size(), static_cast<std::size_t>(r.num_inliers));
    for (int i : r.inliers) EXPECT_LT(i, 40);  // the true group's correspondences
    s.source.surface.clear();
    s.target.surface.clear();
  }
}

TEST(PoseVerifier, MinInlierShareGuardsAgainstUnsupportedPoses) {
  // The same pair, but the candidate with the surface overlap must have at least 90% of the best count:
  // 40 of 60 is not enough, so the inlier count's choice stays.
  TwoMotions s = two_motions(40, 60, 200, 11);
  RegistrarConfig rc = config(EstimatorKind::Mac, 10);
  rc.verify.min_inlier_share = 0.9;
  const Registrar reg(rc);
  s.source.surface = reg.verification_surface(s.cloud_source);
  s.target.surface = reg.verification_surface(s.cloud_target);
  const RegistrationResult r = reg.align(s.source, s.target);
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(close_to(r.T_target_source, s.T_wrong));
  EXPECT_FALSE(r.diagnostics.verification.changed);
}

TEST(PoseVerifier, DeterministicForASeedAndAnyThreadCount) {
  TwoMotions s = two_motions(40, 60, 200, 21);
  std::vector<Eigen::Matrix4d> results;
  for (int threads : {1, 2, 1}) {
    const Registrar reg(config(EstimatorKind::Mac, 10, threads));
    s.source.surface = reg.verification_surface(s.cloud_source);
    s.target.surface = reg.verification_surface(s.cloud_target);
    const RegistrationResult r = reg.align(s.source, s.target);
    ASSERT_TRUE(r.converged);
    results.push_back(r.T_target_source);
  }
  EXPECT_EQ(results[0], results[1]);
  EXPECT_EQ(results[0], results[2]);
  EXPECT_TRUE(close_to(results[0], s.T_true));
}

TEST(PoseVerifier, WithoutSurfacesTheKeypointsAreScored) {
  // No surfaces in the features: the keypoints stand in (both groups' keypoints lie on the clouds, so the
  // true motion still lays more of them onto the target's keypoints than the wrong one does).
  TwoMotions s = two_motions(40, 60, 200, 31);
  const RegistrationResult r = Registrar(config(EstimatorKind::Ransac, 10)).align(s.source, s.target);
  ASSERT_TRUE(r.converged);
  EXPECT_GE(r.diagnostics.verification.candidates, 2);
  EXPECT_GE(r.diagnostics.verification.overlap, 0.0);
}

TEST(PoseVerifier, BadSettingsAreErrors) {
  VerifyConfig vc;
  EXPECT_NO_THROW(check_verify_config(vc));
  for (auto bad :
       {+[](VerifyConfig& c) { c.top_k = -1; }, +[](VerifyConfig& c) { c.distance_ratio = 0.f; },
        +[](VerifyConfig& c) { c.max_source_points = 0; }, +[](VerifyConfig& c) { c.min_inlier_share = 1.5; },
        +[](VerifyConfig& c) { c.voxel_ratio = -1.f; }}) {
    VerifyConfig c;
    bad(c);
    EXPECT_THROW(check_verify_config(c), InputError);
    RegistrarConfig rc = config(EstimatorKind::Ransac, 0);
    rc.verify = c;
    EXPECT_THROW(Registrar{rc}, InputError);
  }
}
