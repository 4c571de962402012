// SPDX-License-Identifier: BSD-3-Clause
// The compatibility-guided (SC2-PCR-style) estimator: low inlier ratios where RANSAC fails, determinism,
// degenerate inputs, the candidate cap, and the Registrar's estimator choice.
#include <spherenet/registration/compat_estimator.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/result_json.hpp>

#include <gtest/gtest.h>

#include "low_overlap_helpers.hpp"
#include "test_helpers.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <random>

using namespace spherenet;

namespace {

constexpr float kThreshold = 0.05f;  // the default RANSAC threshold
using test::as_features;
using test::close_to;
using test::make_low_overlap;
using test::rotation_error_deg;
using test::Synthetic;
using test::transformed;
using test::translation_error;

}  // namespace

TEST(CompatEstimator, RecoversTheTransformAtNinetySevenPercentOutliersWhereRansacFails) {
  // 1000 correspondences, 30 true (3%), in a 1 m overlap region of the 4 m scene. A 3-sample RANSAC draws
  // three inliers with probability 0.03^3 = 2.7e-5 per iteration, ~1.3 times in 50k iterations, and PCL's
  // registration model also rejects samples closer than the correspondence cloud's mean principal std
  // (~1.15 m here), which most inlier triples of a 1 m region are: it finds the pose only by luck.
  int ransac_runs = 0, ransac_found = 0;
  for (std::uint64_t seed : {11u, 12u, 13u, 14u}) {
    SCOPED_TRACE(seed);
    const Synthetic s = make_low_overlap(1000, 30, 1.0f, seed);
    const CompatResult c = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, CompatConfig{}, 2);
    ASSERT_TRUE(c.converged);
    EXPECT_LT(rotation_error_deg(c.T_target_source, s.T), 0.5);
    EXPECT_LT(translation_error(c.T_target_source, s.T), 0.01);
    // Nearly every true inlier found, and hardly any outlier agrees with T by chance.
    const auto true_inliers = std::count_if(c.inliers.begin(), c.inliers.end(), [&](int i) { return i < s.inliers; });
    EXPECT_GE(true_inliers, 28);
    EXPECT_LE(c.inliers.size(), 34u);
    EXPECT_EQ(c.num_candidates, 1000);
    EXPECT_GT(c.num_hypotheses, 0);

    // The same correspondences through PCL RANSAC with its default 50k iterations, three seeds each.
    ransac_found += test::ransac_runs_finding_the_pose(s, &ransac_runs);
  }
  // SC2 4 of 4; RANSAC fails in most runs (measured: 3 of 12 found).
  EXPECT_LE(2 * ransac_found, ransac_runs) << "RANSAC found the pose in " << ransac_found << " of " << ransac_runs;
  std::printf("RANSAC 50k found the pose in %d of %d runs\n", ransac_found, ransac_runs);
}

TEST(CompatEstimator, InliersAreCountedByPclOverAllCorrespondences) {
  const Synthetic s = make_low_overlap(600, 40, 1.5f, 21);
  const CompatResult c = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold);
  ASSERT_TRUE(c.converged);
  EXPECT_EQ(c.inliers, registration_inliers(s.source, s.target, s.corr, c.T_target_source, kThreshold));
  // The definition, by hand: |T s - t| < threshold in float.
  std::vector<int> by_hand;
  const Eigen::Matrix4f T = c.T_target_source.cast<float>();
  for (std::size_t i = 0; i < s.corr.size(); ++i) {
    const Eigen::Vector4f p = T * s.source[i].homogeneous();
    if ((p.head<3>() - s.target[i]).squaredNorm() < kThreshold * kThreshold) by_hand.push_back(static_cast<int>(i));
  }
  EXPECT_EQ(c.inliers, by_hand);
}

TEST(CompatEstimator, DeterministicAndIndependentOfThreadCount) {
  const Synthetic s = make_low_overlap(2000, 60, 1.5f, 31);
  const CompatResult a = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, CompatConfig{}, 1);
  const CompatResult b = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, CompatConfig{}, 2);
  const CompatResult c = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, CompatConfig{}, 2);
  ASSERT_TRUE(a.converged);
  EXPECT_TRUE(close_to(a.T_target_source, s.T));
  for (const CompatResult* other : {&b, &c}) {
    EXPECT_EQ(a.T_target_source, other->T_target_source);  // bit-identical
    EXPECT_EQ(a.inliers, other->inliers);
    EXPECT_EQ(a.num_seeds, other->num_seeds);
    EXPECT_EQ(a.num_hypotheses, other->num_hypotheses);
    EXPECT_EQ(a.best_seed_inliers, other->best_seed_inliers);
  }
}

TEST(CompatEstimator, LocalRefitOptionKeepsTheResultAndTheDeterminism) {
  const Synthetic s = make_low_overlap(2000, 60, 1.5f, 33);
  CompatConfig cfg;
  cfg.local_refit = true;
  const CompatResult a = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, cfg, 1);
  const CompatResult b = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, cfg, 2);
  const CompatResult plain = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold);
  ASSERT_TRUE(a.converged);
  EXPECT_TRUE(close_to(a.T_target_source, s.T));
  EXPECT_EQ(a.T_target_source, b.T_target_source);
  EXPECT_EQ(a.inliers, b.inliers);
  // The refit only ever raises a hypothesis' count.
  EXPECT_GE(a.best_seed_inliers, plain.best_seed_inliers);
}

TEST(CompatEstimator, CandidateCapKeepsTheBestByDescriptorDistance) {
  // 30 inliers among 1500; a cap of 200 keeps them when their descriptors are the closest ...
  const Synthetic good = make_low_overlap(1500, 30, 1.5f, 41, 0.2f, 0.6f);
  CompatConfig cfg;
  cfg.max_candidates = 200;
  const CompatResult a = estimate_rigid_compat(good.source, good.target, good.corr, kThreshold, cfg);
  EXPECT_EQ(a.num_candidates, 200);
  ASSERT_TRUE(a.converged);
  EXPECT_TRUE(close_to(a.T_target_source, good.T));
  // ... and loses them when they are the farthest (the graph never sees them; verification alone cannot
  // recover them).
  const Synthetic bad = make_low_overlap(1500, 30, 1.5f, 41, 0.9f, 0.6f);
  const CompatResult b = estimate_rigid_compat(bad.source, bad.target, bad.corr, kThreshold, cfg);
  EXPECT_FALSE(b.converged && close_to(b.T_target_source, bad.T));
}

TEST(CompatEstimator, TwoConsistentMotionsGiveOneOfThem) {
  // Every correspondence agrees with motion A (first group) or motion B (second group), no outliers.
  std::mt19937_64 rng(51);
  const Eigen::Matrix4d A = test::random_rigid(rng, 1.0), B = test::random_rigid(rng, 1.0);
  const auto make = [&](int na, int nb) { return test::make_two_motions(rng, A, B, na, nb); };
  {
    const Synthetic s = make(150, 150);  // a tie: either motion is a right answer
    const CompatResult c = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold);
    ASSERT_TRUE(c.converged);
    const bool is_a = close_to(c.T_target_source, A), is_b = close_to(c.T_target_source, B);
    EXPECT_TRUE(is_a != is_b);
    EXPECT_GE(c.inliers.size(), 150u);
    for (int i : c.inliers) EXPECT_EQ(i < 150, is_a) << "inlier " << i << " belongs to the other motion";
  }
  {
    const Synthetic s = make(120, 180);  // B has more support: B wins
    const CompatResult c = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold);
    ASSERT_TRUE(c.converged);
    EXPECT_TRUE(close_to(c.T_target_source, B));
    EXPECT_GE(c.inliers.size(), 180u);
  }
}

TEST(CompatEstimator, CollinearCorrespondencesGiveNoTransform) {
  // All points on one line: the rotation about it is not determined, so no hypothesis is fitted.
  std::mt19937_64 rng(61);
  const Eigen::Matrix4d T = test::random_rigid(rng, 1.0);
  const Synthetic s = test::make_collinear(rng, T, 300);
  const CompatResult c = estimate_rigid_compat(s.source, s.target, s.corr, kThreshold);
  EXPECT_FALSE(c.converged);
  EXPECT_EQ(c.num_hypotheses, 0);
  EXPECT_GT(c.num_seeds, 0);
}

TEST(CompatEstimator, TooFewOrNoCorrespondences) {
  const Synthetic s = make_low_overlap(10, 10, 1.5f, 71);
  for (std::size_t n : {0u, 1u, 2u}) {
    const Correspondences few(s.corr.begin(), s.corr.begin() + static_cast<long>(n));
    const CompatResult c = estimate_rigid_compat(s.source, s.target, few, kThreshold);
    EXPECT_FALSE(c.converged) << n;
    EXPECT_TRUE(c.inliers.empty());
    EXPECT_TRUE(c.T_target_source.isIdentity());
  }
  EXPECT_TRUE(registration_inliers(s.source, s.target, {}, Eigen::Matrix4d::Identity(), kThreshold).empty());
  // Empty keypoint sets with no correspondences are fine too.
  EXPECT_FALSE(estimate_rigid_compat({}, {}, {}, kThreshold).converged);
  // Three exact ones are enough.
  const Correspondences three(s.corr.begin(), s.corr.begin() + 3);
  const CompatResult c = estimate_rigid_compat(s.source, s.target, three, kThreshold);
  ASSERT_TRUE(c.converged);
  EXPECT_EQ(c.inliers.size(), 3u);
}

TEST(CompatEstimator, BadIndicesAndSettingsAreErrors) {
  const Synthetic s = make_low_overlap(10, 10, 1.5f, 81);
  Correspondences bad = s.corr;
  bad[3].target = 10;
  EXPECT_THROW(estimate_rigid_compat(s.source, s.target, bad, kThreshold), std::out_of_range);
  bad[3] = {-1, 0, 0.f};
  EXPECT_THROW(estimate_rigid_compat(s.source, s.target, bad, kThreshold), std::out_of_range);
  EXPECT_THROW(estimate_rigid_compat(s.source, s.target, s.corr, 0.f), InputError);
  CompatConfig cfg;
  cfg.k2 = 2;
  EXPECT_THROW(estimate_rigid_compat(s.source, s.target, s.corr, kThreshold, cfg), InputError);
  cfg = CompatConfig{};
  cfg.seed_ratio = 0.0;
  EXPECT_THROW(check_compat_config(cfg, kThreshold), InputError);
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;
  rc.estimator = EstimatorKind::Sc2;
  rc.compat.max_candidates = 0;
  EXPECT_THROW(Registrar{rc}, InputError);
  EXPECT_EQ(parse_estimator_kind("both"), EstimatorKind::Both);
  EXPECT_EQ(to_string(EstimatorKind::Sc2), "sc2");
  EXPECT_EQ(parse_estimator_kind("mac"), EstimatorKind::Mac);
  EXPECT_THROW(parse_estimator_kind("macs"), InputError);
}

namespace {

RegistrationResult align_with(EstimatorKind kind, const Features& a, const Features& b) {
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;  // no model to load; align(Features) only matches and estimates
  rc.estimator = kind;
  rc.num_threads = 2;
  rc.trust.min_inlier_ratio = 0.02;  // the pairs below have 3% true correspondences
  return Registrar(rc).align(a, b);
}

}  // namespace

TEST(CompatEstimator, RegistrarChoosesTheEstimatorAndRecordsTheWinner) {
  // 1300 correspondences, 40 true (3%) in a 1 m overlap region; a data seed on which the Registrar's
  // RANSAC misses the pose (asserted below).
  const Synthetic s = make_low_overlap(1300, 40, 1.0f, 91);
  const auto [src, tgt] = as_features(s, 92);

  const RegistrationResult ransac = align_with(EstimatorKind::Ransac, src, tgt);
  ASSERT_EQ(ransac.num_correspondences, 1300);
  EXPECT_EQ(ransac.estimator, EstimatorKind::Ransac);
  EXPECT_EQ(ransac.estimator_requested, EstimatorKind::Ransac);
  EXPECT_FALSE(ransac.converged && close_to(ransac.T_target_source, s.T));
  EXPECT_FALSE(ransac.trusted);
  EXPECT_EQ(ransac.times.sc2, 0.0);

  const RegistrationResult sc2 = align_with(EstimatorKind::Sc2, src, tgt);
  ASSERT_TRUE(sc2.converged);
  EXPECT_EQ(sc2.estimator, EstimatorKind::Sc2);
  EXPECT_FALSE(sc2.estimator_fallback);
  EXPECT_EQ(sc2.ransac_iterations, 0);  // RANSAC did not run
  EXPECT_TRUE(close_to(sc2.T_target_source, s.T));
  EXPECT_GE(sc2.num_inliers, 38);
  EXPECT_TRUE(sc2.trusted);  // the trust rule judges the chosen hypothesis
  EXPECT_EQ(sc2.inliers,
            registration_inliers(s.source, s.target, sc2.correspondences, sc2.T_target_source, kThreshold));

  const RegistrationResult both = align_with(EstimatorKind::Both, src, tgt);
  EXPECT_EQ(both.estimator_requested, EstimatorKind::Both);
  EXPECT_EQ(both.estimator, EstimatorKind::Sc2);
  EXPECT_GT(both.sc2_verified_inliers, both.ransac_verified_inliers);
  EXPECT_GT(both.ransac_iterations, 0);  // RANSAC ran too
  EXPECT_EQ(both.T_target_source, sc2.T_target_source);
  EXPECT_TRUE(both.trusted);
}

TEST(CompatEstimator, BothKeepsRansacWhenItHasMoreInliersAndWrongPairsStayUntrusted) {
  // Easy pair (50% inliers over the whole box): both estimators find T; the kept one has the most inliers.
  const Synthetic easy = make_low_overlap(400, 200, 4.f, 101);
  const auto [a, b] = as_features(easy, 102);
  const RegistrationResult both = align_with(EstimatorKind::Both, a, b);
  ASSERT_TRUE(both.converged);
  EXPECT_TRUE(close_to(both.T_target_source, easy.T));
  EXPECT_TRUE(both.estimator == EstimatorKind::Sc2 ? both.sc2_verified_inliers > both.ransac_verified_inliers
                                                   : both.ransac_verified_inliers >= both.sc2_verified_inliers);

  // Pure outliers (a wrong pair): whatever hypothesis wins, it is not trusted.
  const Synthetic wrong = make_low_overlap(1000, 0, 1.5f, 111);
  const auto [c, d] = as_features(wrong, 112);
  for (EstimatorKind kind : {EstimatorKind::Ransac, EstimatorKind::Sc2, EstimatorKind::Both}) {
    const RegistrationResult r = align_with(kind, c, d);
    EXPECT_FALSE(r.trusted) << to_string(kind);
    EXPECT_LT(r.trust_inliers, 30) << to_string(kind);
  }
}

TEST(CompatEstimator, TopKInputBuildsTheGraphFromTheCandidateList) {
  const Synthetic s = make_low_overlap(1300, 40, 1.0f, 91);
  const auto [src, tgt] = as_features(s, 92);
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;
  rc.estimator = EstimatorKind::Sc2;
  rc.compat_input = CompatInput::TopK;
  rc.candidates.k = 2;
  rc.num_threads = 2;
  const RegistrationResult r = Registrar(rc).align(src, tgt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.estimator, EstimatorKind::Sc2);
  // The mutual matches (1300) first, then second neighbours, up to the cap.
  EXPECT_EQ(r.num_correspondences, 1300);
  EXPECT_GT(r.sc2_candidates, 1300);
  EXPECT_LE(r.sc2_candidates, rc.compat.max_candidates);
  EXPECT_TRUE(close_to(r.T_target_source, s.T));
  // Inliers index the registration's (mutual) correspondences, counted as for RANSAC.
  EXPECT_EQ(r.inliers, registration_inliers(s.source, s.target, r.correspondences, r.T_target_source, kThreshold));
  EXPECT_GE(r.num_inliers, 38);
  // The JSON records the choice, the winner and SC2's evidence.
  const std::string json = to_json(r);
  EXPECT_NE(json.find("\"estimator\": \"sc2\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"estimator_used\": \"sc2\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"estimator_fallback\": false"), std::string::npos) << json;
  EXPECT_NE(json.find("\"sc2_candidates\": " + std::to_string(r.sc2_candidates)), std::string::npos) << json;
  EXPECT_NE(json.find("\"sc2\": "), std::string::npos) << json;  // stage time
  EXPECT_EQ(parse_compat_input("topk"), CompatInput::TopK);
  EXPECT_THROW(parse_compat_input("all"), InputError);
}
