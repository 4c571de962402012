// SPDX-License-Identifier: BSD-3-Clause
// The maximal-clique (MAC-style) estimator: low inlier ratios where RANSAC fails, the clique enumeration
// against brute force, its bound, determinism over thread counts, degenerate inputs, and the Registrar's
// mac / all estimators with the verification evidence in the result JSON.
#include <spherenet/registration/estimator.hpp>
#include <spherenet/registration/mac_estimator.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/result_json.hpp>

#include <gtest/gtest.h>

#include "low_overlap_helpers.hpp"
#include "test_helpers.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>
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

RegistrarConfig registrar_config(EstimatorKind kind, int threads = 2) {
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;  // no model to load; align(Features) only matches and estimates
  rc.estimator = kind;
  rc.mac_verify_candidates = 0;  // plain MAC over the mutual matches; the default (3) has its own test
  rc.num_threads = threads;
  return rc;
}

}  // namespace

TEST(MacEstimator, RecoversTheTransformAtNinetySevenPercentOutliersWhereRansacFails) {
  // 1000 correspondences, 30 true (3%) in a 1 m overlap region of a 4 m scene (the SC2 test's data).
  int ransac_runs = 0, ransac_found = 0;
  for (std::uint64_t seed : {11u, 12u, 13u, 14u}) {
    SCOPED_TRACE(seed);
    const Synthetic s = make_low_overlap(1000, 30, 1.0f, seed);
    const MacResult m = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, MacConfig{}, 2);
    ASSERT_TRUE(m.converged);
    EXPECT_LT(rotation_error_deg(m.T_target_source, s.T), 0.5);
    EXPECT_LT(translation_error(m.T_target_source, s.T), 0.01);
    const auto true_inliers = std::count_if(m.inliers.begin(), m.inliers.end(), [&](int i) { return i < s.inliers; });
    EXPECT_GE(true_inliers, 28);
    EXPECT_LE(m.inliers.size(), 34u);
    EXPECT_EQ(m.num_candidates, 1000);
    EXPECT_GT(m.num_cliques, 0);
    EXPECT_GT(m.num_hypotheses, 0);
    EXPECT_GE(m.best_clique_size, 3);
    // The same correspondences through PCL RANSAC with its default 50k iterations, three seeds each.
    ransac_found += test::ransac_runs_finding_the_pose(s, &ransac_runs);
  }
  // MAC 4 of 4; RANSAC fails in most runs.
  EXPECT_LE(2 * ransac_found, ransac_runs) << "RANSAC found the pose in " << ransac_found << " of " << ransac_runs;
  std::printf("RANSAC 50k found the pose in %d of %d runs\n", ransac_found, ransac_runs);
}

TEST(MacEstimator, FindsEveryMaximalCliqueOfASmallGraph) {
  // 18 correspondences, a dense-ish mixture: the count of maximal cliques (>= 3) equals brute force over
  // all 2^18 subsets of the same compatibility rule (| |s_i - s_j| - |t_i - t_j| | < 2 x threshold).
  std::mt19937_64 rng(5);
  const Eigen::Matrix4d T = test::random_rigid(rng, 0.5);
  std::uniform_real_distribution<float> u(-0.4f, 0.4f);
  Synthetic s;
  const int n = 18;
  for (int i = 0; i < n; ++i) {
    const Point p(u(rng), u(rng), u(rng));
    s.source.push_back(p);
    // Half exact, half perturbed by up to 0.15 m: many partial compatibilities.
    const Point noise = i % 2 ? Point(Point(u(rng), u(rng), u(rng)) * 0.375f) : Point(Point::Zero());
    s.target.push_back(transformed(T, p) + noise);
    s.corr.push_back({i, i, 0.f});
  }
  const float tau = 2.f * kThreshold;
  std::vector<std::uint32_t> adj(n, 0u);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (i != j && std::abs((s.source[i] - s.source[j]).norm() - (s.target[i] - s.target[j]).norm()) < tau)
        adj[i] |= 1u << j;
  long brute = 0;
  for (std::uint32_t set = 1; set < (1u << n); ++set) {
    if (__builtin_popcount(set) < 3) continue;
    bool clique = true;
    for (int i = 0; i < n && clique; ++i)
      if ((set >> i & 1u) && (adj[i] | 1u << i) != ((adj[i] | 1u << i) | set)) clique = false;
    if (!clique) continue;
    bool maximal = true;
    for (int v = 0; v < n && maximal; ++v)
      if (!(set >> v & 1u) && (adj[v] & set) == set) maximal = false;
    brute += maximal;
  }
  ASSERT_GT(brute, 3);
  const MacResult m = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold);
  EXPECT_EQ(m.num_cliques, brute);
  EXPECT_EQ(m.truncated_nodes, 0);
  EXPECT_GT(m.num_selected, 0);
  EXPECT_LE(m.num_selected, n);
}

TEST(MacEstimator, DeterministicAndIndependentOfThreadCount) {
  const Synthetic s = make_low_overlap(2000, 60, 1.5f, 31);
  MacConfig cfg;
  cfg.max_candidates = 2000;  // above the parallel threshold
  cfg.keep_hypotheses = 5;
  const MacResult a = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, cfg, 1);
  ASSERT_TRUE(a.converged);
  EXPECT_TRUE(close_to(a.T_target_source, s.T));
  for (int threads : {2, 3, 2}) {
    SCOPED_TRACE(threads);
    const MacResult b = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, cfg, threads);
    EXPECT_EQ(a.T_target_source, b.T_target_source);  // bit-identical
    EXPECT_EQ(a.inliers, b.inliers);
    EXPECT_EQ(a.num_cliques, b.num_cliques);
    EXPECT_EQ(a.num_selected, b.num_selected);
    EXPECT_EQ(a.num_hypotheses, b.num_hypotheses);
    EXPECT_EQ(a.truncated_nodes, b.truncated_nodes);
    EXPECT_EQ(a.best_clique_size, b.best_clique_size);
    ASSERT_EQ(a.hypotheses.size(), b.hypotheses.size());
    for (std::size_t k = 0; k < a.hypotheses.size(); ++k) {
      EXPECT_EQ(a.hypotheses[k].T, b.hypotheses[k].T);
    }
  }
}

TEST(MacEstimator, EnumerationBoundStopsDenseSearchesAndStillGivesAResult) {
  // Half of 600 correspondences agree: a dense inlier graph with noise has very many maximal cliques.
  const Synthetic s = make_low_overlap(600, 300, 1.0f, 35);
  MacConfig tight;
  tight.max_calls_per_node = 5;
  const MacResult t = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, tight);
  const MacResult d = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold);
  EXPECT_GT(t.truncated_nodes, 0);
  EXPECT_LE(t.num_cliques, d.num_cliques);
  ASSERT_TRUE(t.converged);
  EXPECT_TRUE(close_to(t.T_target_source, s.T));
  ASSERT_TRUE(d.converged);
  EXPECT_TRUE(close_to(d.T_target_source, s.T));
  // The hypothesis cap: only the heaviest clique is fitted.
  MacConfig one;
  one.max_hypotheses = 1;
  const MacResult o = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, one);
  EXPECT_LE(o.num_hypotheses, 1);
  EXPECT_GE(o.num_selected, 1);
}

TEST(MacEstimator, WorkBoundCutsDenseSearchesAndKeepsThePose) {
  // The work bound stops an outer vertex once its pivot scans compared max_work_per_node 64-bit words: on a
  // dense pair it truncates more vertices than the call bound alone and still gives the pose.
  const Synthetic s = make_low_overlap(600, 300, 1.0f, 35);
  MacConfig unbounded;
  unbounded.max_work_per_node = 0;
  const MacResult d = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, unbounded);
  ASSERT_TRUE(d.converged);
  // The default bound (10000 words) already cuts this graph's searches.
  const MacResult b = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold);
  EXPECT_GT(b.truncated_nodes, d.truncated_nodes);
  ASSERT_TRUE(b.converged);
  EXPECT_TRUE(close_to(b.T_target_source, s.T));
  MacConfig work;
  work.max_work_per_node = 200;
  const MacResult w = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, work);
  EXPECT_GT(w.truncated_nodes, d.truncated_nodes);
  EXPECT_LT(w.num_cliques, d.num_cliques);
  EXPECT_EQ(w.num_edges, d.num_edges);
  ASSERT_TRUE(w.converged);
  EXPECT_TRUE(close_to(w.T_target_source, s.T));
  EXPECT_GE(w.inliers.size(), 290u);
  // A clean inlier set is one large clique: a search stopped inside it completes its path and reports it.
  const Synthetic clean = make_low_overlap(300, 300, 1.0f, 37);
  const MacResult c = estimate_rigid_mac(clean.source, clean.target, clean.corr, kThreshold, work);
  EXPECT_GT(c.truncated_nodes, 0);
  EXPECT_GE(c.num_cliques, 1);
  ASSERT_TRUE(c.converged);
  EXPECT_TRUE(close_to(c.T_target_source, clean.T));
  EXPECT_GE(c.inliers.size(), 295u);
  // A bound no search reaches changes nothing.
  work.max_work_per_node = 2000000000;
  const MacResult u = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, work);
  EXPECT_EQ(u.num_cliques, d.num_cliques);
  EXPECT_EQ(u.truncated_nodes, d.truncated_nodes);
  EXPECT_EQ(u.T_target_source, d.T_target_source);
  // On a dense graph above the parallel threshold: bit-identical for any thread count.
  const Synthetic big = make_low_overlap(1500, 700, 1.0f, 36);
  MacConfig bounded;
  bounded.max_candidates = 1500;
  bounded.max_work_per_node = 2000;
  const MacResult a = estimate_rigid_mac(big.source, big.target, big.corr, kThreshold, bounded, 1);
  ASSERT_TRUE(a.converged);
  EXPECT_TRUE(close_to(a.T_target_source, big.T));
  EXPECT_GT(a.truncated_nodes, 0);
  for (int threads : {2, 3}) {
    SCOPED_TRACE(threads);
    const MacResult b = estimate_rigid_mac(big.source, big.target, big.corr, kThreshold, bounded, threads);
    EXPECT_EQ(a.T_target_source, b.T_target_source);
    EXPECT_EQ(a.inliers, b.inliers);
    EXPECT_EQ(a.num_cliques, b.num_cliques);
    EXPECT_EQ(a.truncated_nodes, b.truncated_nodes);
    EXPECT_EQ(a.num_selected, b.num_selected);
  }
}

TEST(MacEstimator, PrescreenCountsOnlyTheStrongFitsOverTheVerificationList) {
  // Graph and first count over the 1000 correspondences, verification over a longer list (the same plus
  // 2000 random ones): without the prescreen every fit is counted over the long list, with it only those
  // with at least the share of the best first count; the pose is the same.
  const Synthetic s = make_low_overlap(1000, 30, 1.0f, 12);
  Correspondences longer = s.corr;
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(s.source.size()) - 1);
  for (int k = 0; k < 2000; ++k) longer.push_back({pick(rng), pick(rng), 1.f});
  const auto with_share = [&](float share) {
    MacConfig c;
    c.prescreen_share = share;
    c.max_verified = 0;  // every fit above the share
    MacResult r = estimate_rigid_mac(s.source, s.target, s.corr, longer, kThreshold, c);
    EXPECT_TRUE(r.converged) << "share " << share;
    EXPECT_TRUE(close_to(r.T_target_source, s.T)) << "share " << share;
    return r;
  };
  const MacResult all = with_share(0.f);
  EXPECT_EQ(all.num_verified, all.num_hypotheses);
  const MacResult p = with_share(0.5f);
  EXPECT_EQ(p.num_hypotheses, all.num_hypotheses);
  EXPECT_GE(p.num_verified, 1);
  EXPECT_LT(4 * p.num_verified, p.num_hypotheses);
  EXPECT_EQ(p.inliers, all.inliers);
  // A cap on the fits counted over the long list: the strongest first counts, the same pose.
  MacConfig capped;
  capped.prescreen_share = 0.f;
  capped.max_verified = 3;
  const MacResult c = estimate_rigid_mac(s.source, s.target, s.corr, longer, kThreshold, capped);
  ASSERT_TRUE(c.converged);
  EXPECT_TRUE(close_to(c.T_target_source, s.T));
  EXPECT_EQ(c.num_verified, 3);
  EXPECT_EQ(c.inliers, all.inliers);
  // One list (the graph's is the verification list): nothing to prescreen.
  MacConfig pre;
  pre.prescreen_share = 0.5f;
  const MacResult one = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold, pre);
  EXPECT_EQ(one.num_verified, one.num_hypotheses);
}

TEST(MacEstimator, TwoConsistentMotionsGiveOneOfThem) {
  std::mt19937_64 rng(51);
  const Eigen::Matrix4d A = test::random_rigid(rng, 1.0), B = test::random_rigid(rng, 1.0);
  const auto make = [&](int na, int nb) { return test::make_two_motions(rng, A, B, na, nb); };
  {
    const Synthetic s = make(150, 150);  // a tie: either motion is a right answer
    const MacResult m = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold);
    ASSERT_TRUE(m.converged);
    const bool is_a = close_to(m.T_target_source, A), is_b = close_to(m.T_target_source, B);
    EXPECT_TRUE(is_a != is_b);
    EXPECT_GE(m.inliers.size(), 150u);
    for (int i : m.inliers) EXPECT_EQ(i < 150, is_a) << "inlier " << i << " belongs to the other motion";
  }
  {
    const Synthetic s = make(120, 180);  // B has more support: B wins
    const MacResult m = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold);
    ASSERT_TRUE(m.converged);
    EXPECT_TRUE(close_to(m.T_target_source, B));
    EXPECT_GE(m.inliers.size(), 180u);
  }
}

TEST(MacEstimator, CollinearCorrespondencesGiveNoTransform) {
  std::mt19937_64 rng(61);
  const Eigen::Matrix4d T = test::random_rigid(rng, 1.0);
  const Synthetic s = test::make_collinear(rng, T, 300);
  const MacResult m = estimate_rigid_mac(s.source, s.target, s.corr, kThreshold);
  EXPECT_FALSE(m.converged);
  EXPECT_EQ(m.num_hypotheses, 0);
  EXPECT_GT(m.num_cliques, 0);  // the whole line is one clique; it fixes no rotation about itself
  EXPECT_TRUE(m.T_target_source.isIdentity());
}

TEST(MacEstimator, TooFewOrNoCorrespondences) {
  const Synthetic s = make_low_overlap(10, 10, 1.5f, 71);
  for (std::size_t n : {0u, 1u, 2u}) {
    const Correspondences few(s.corr.begin(), s.corr.begin() + static_cast<long>(n));
    const MacResult m = estimate_rigid_mac(s.source, s.target, few, kThreshold);
    EXPECT_FALSE(m.converged) << n;
    EXPECT_TRUE(m.inliers.empty());
    EXPECT_TRUE(m.T_target_source.isIdentity());
  }
  EXPECT_FALSE(estimate_rigid_mac({}, {}, {}, kThreshold).converged);
  const Correspondences three(s.corr.begin(), s.corr.begin() + 3);
  const MacResult m = estimate_rigid_mac(s.source, s.target, three, kThreshold);
  ASSERT_TRUE(m.converged);
  EXPECT_EQ(m.inliers.size(), 3u);
  EXPECT_EQ(m.num_cliques, 1);
  // Three pure outliers: no 3-clique, no transform.
  const Synthetic o = make_low_overlap(3, 0, 1.5f, 72);
  EXPECT_FALSE(estimate_rigid_mac(o.source, o.target, o.corr, kThreshold).converged);
}

TEST(MacEstimator, BadIndicesAndSettingsAreErrors) {
  const Synthetic s = make_low_overlap(10, 10, 1.5f, 81);
  Correspondences bad = s.corr;
  bad[3].target = 10;
  EXPECT_THROW(estimate_rigid_mac(s.source, s.target, bad, kThreshold), std::out_of_range);
  bad[3] = {-1, 0, 0.f};
  EXPECT_THROW(estimate_rigid_mac(s.source, s.target, bad, kThreshold), std::out_of_range);
  EXPECT_THROW(estimate_rigid_mac(s.source, s.target, s.corr, 0.f), InputError);
  for (int k = 0; k < 9; ++k) {
    MacConfig cfg;
    if (k == 8) cfg.max_verified = -1;
    if (k == 5) cfg.max_work_per_node = -1;
    if (k == 6) cfg.prescreen_share = 1.5f;
    if (k == 7) cfg.prescreen_share = -0.1f;
    if (k == 0) cfg.min_clique_size = 2;
    if (k == 1) cfg.max_calls_per_node = 0;
    if (k == 2) cfg.max_hypotheses = 0;
    if (k == 3) cfg.min_common = -1;
    if (k == 4) cfg.compatibility_ratio = 0.f;
    EXPECT_THROW(check_mac_config(cfg, kThreshold), InputError) << k;
  }
  RegistrarConfig rc = registrar_config(EstimatorKind::Mac);
  rc.mac.max_candidates = 2;
  EXPECT_THROW(Registrar{rc}, InputError);
  rc.estimator = EstimatorKind::Ransac;  // MAC settings are checked only when MAC runs
  EXPECT_NO_THROW(Registrar{rc});
  EXPECT_EQ(parse_estimator_kind("ransac"), EstimatorKind::Ransac);
  EXPECT_THROW(parse_estimator_kind("sc2"), InputError);
  EXPECT_EQ(to_string(EstimatorKind::Mac), "mac");
}

TEST(MacEstimator, RegistrarRecordsTheWinnerAndItsEvidence) {
  // 1300 correspondences, 40 true: RANSAC misses the pose, MAC finds it.
  const Synthetic s = make_low_overlap(1300, 40, 1.0f, 91);
  const auto [src, tgt] = as_features(s, 92);
  const RegistrationResult ransac = Registrar(registrar_config(EstimatorKind::Ransac)).align(src, tgt);
  EXPECT_FALSE(ransac.converged && close_to(ransac.T_target_source, s.T));
  EXPECT_EQ(ransac.diagnostics.estimator_requested, "ransac");

  const RegistrationResult mac = Registrar(registrar_config(EstimatorKind::Mac)).align(src, tgt);
  ASSERT_TRUE(mac.converged);
  EXPECT_EQ(mac.diagnostics.estimator_requested, "mac");
  EXPECT_EQ(mac.diagnostics.estimator, "mac");
  EXPECT_FALSE(mac.diagnostics.estimator_fallback);
  EXPECT_EQ(mac.diagnostics.estimate.ransac_iterations, 0);
  EXPECT_TRUE(close_to(mac.T_target_source, s.T));
  EXPECT_GE(mac.num_inliers, 38);
  EXPECT_GT(mac.confidence, ransac.confidence);  // the right pose is the more confident one
  EXPECT_GT(mac.times.mac, 0.0);
  EXPECT_GT(mac.diagnostics.estimate.mac_cliques, 0);
  EXPECT_EQ(mac.inliers,
            registration_inliers(s.source, s.target, mac.correspondences, mac.T_target_source, kThreshold));
  const std::string json = to_json(mac);
  EXPECT_NE(json.find("\"estimator\": \"mac\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"cliques\": " + std::to_string(mac.diagnostics.estimate.mac_cliques)), std::string::npos)
      << json;
  EXPECT_NE(json.find("\"schema_version\": 1"), std::string::npos) << json;

  // Surface-overlap verification on: the JSON carries its evidence.
  RegistrarConfig vc = registrar_config(EstimatorKind::Mac);
  vc.verify.top_k = 5;
  const RegistrationResult v = Registrar(vc).align(src, tgt);
  ASSERT_TRUE(v.converged);
  EXPECT_TRUE(close_to(v.T_target_source, s.T));
  EXPECT_GT(v.diagnostics.verification.candidates, 1);
  EXPECT_EQ(v.diagnostics.verification.method, "overlap");
  const std::string vj = to_json(v);
  EXPECT_NE(vj.find("\"method\": \"overlap\""), std::string::npos) << vj;
  EXPECT_NE(vj.find("\"verify\": "), std::string::npos) << vj;  // stage time
}

TEST(MacEstimator, TheDefaultIsMacVerifiedOverTheTopThreeCandidates) {
  // Issue 11: the default estimator is MAC with its clique fits counted over the top-3 candidates of both
  // directions, RANSAC its fallback. On the pair RANSAC misses, the default configuration finds the pose.
  const RegistrarConfig defaults;
  EXPECT_EQ(defaults.estimator, EstimatorKind::Mac);
  EXPECT_EQ(defaults.mac_verify_candidates, 3);
  const Synthetic s = make_low_overlap(1300, 40, 1.0f, 91);
  const auto [src, tgt] = as_features(s, 92);
  RegistrarConfig rc = defaults;
  rc.descriptor = DescriptorKind::Fpfh;  // no model to load
  rc.num_threads = 2;
  const RegistrationResult r = Registrar(rc).align(src, tgt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.diagnostics.estimator_requested, "mac");
  EXPECT_EQ(r.diagnostics.estimator, "mac");
  EXPECT_TRUE(close_to(r.T_target_source, s.T));
  EXPECT_EQ(r.num_correspondences, 1300);  // the inliers index the mutual matches
  EXPECT_EQ(r.inliers, registration_inliers(s.source, s.target, r.correspondences, r.T_target_source, kThreshold));
  rc.estimator = EstimatorKind::Ransac;
  const RegistrationResult ransac = Registrar(rc).align(src, tgt);
  EXPECT_FALSE(ransac.converged && close_to(ransac.T_target_source, s.T));
  EXPECT_GT(r.confidence, ransac.confidence);
}

TEST(MacEstimator, RegistrarMacFallsBackToRansacWithoutAClique) {
  // Collinear matches: MAC fits nothing, RANSAC's result (or its failure) is reported as a fallback.
  std::mt19937_64 rng(62);
  const Eigen::Matrix4d T = test::random_rigid(rng, 1.0);
  Synthetic s;
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  for (int i = 0; i < 200; ++i) {
    const Point p = Point(1.f, 0.f, 0.f) * u(rng);
    s.source.push_back(p);
    s.target.push_back(transformed(T, p));
    s.corr.push_back({i, i, 0.f});
  }
  const auto [src, tgt] = as_features(s, 63);
  const RegistrationResult r = Registrar(registrar_config(EstimatorKind::Mac)).align(src, tgt);
  EXPECT_TRUE(r.diagnostics.estimator_fallback);
  EXPECT_EQ(r.diagnostics.estimator, "ransac");
  EXPECT_FALSE(r.trusted);
}

TEST(MacEstimator, RegistrarCanVerifyCliquesOverTheCandidateList) {
  const Synthetic s = make_low_overlap(1300, 40, 1.0f, 91);
  const auto [src, tgt] = as_features(s, 92);
  RegistrarConfig rc = registrar_config(EstimatorKind::Mac);
  rc.mac_verify_candidates = 2;
  const RegistrationResult r = Registrar(rc).align(src, tgt);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.diagnostics.estimator, "mac");
  EXPECT_TRUE(close_to(r.T_target_source, s.T));
  // The inliers still index the mutual matches and are PCL's count over them.
  EXPECT_EQ(r.num_correspondences, 1300);
  EXPECT_EQ(r.inliers, registration_inliers(s.source, s.target, r.correspondences, r.T_target_source, kThreshold));
  rc.mac_verify_candidates = -1;
  EXPECT_THROW(Registrar{rc}, InputError);
}
