// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/fpfh.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/matcher.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>

#include <random>

using namespace spherenet;

namespace {
// The same pairs in the same order with bit-identical distances.
void expect_identical(const Correspondences& a, const Correspondences& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].source, b[i].source) << i;
    EXPECT_EQ(a[i].target, b[i].target) << i;
    EXPECT_EQ(a[i].descriptor_distance, b[i].descriptor_distance) << i;
  }
}
}  // namespace

TEST(Matcher, MutualFilterKeepsOnlyReciprocalNearestNeighbours) {
  DescriptorMatrix src(3, 2), tgt(2, 2);
  src << 0.f, 0.f,  // s0 -> t0, and t0's nearest is s0: kept
      0.3f, 0.f,    // s1 -> t0 too, but t0 prefers s0: dropped by the mutual filter
      5.f, 5.f;     // s2 -> t1, t1's nearest is s2: kept
  tgt << 0.1f, 0.f, 5.f, 5.1f;
  const auto mutual = match_descriptors(src, tgt, MatcherConfig{true});
  ASSERT_EQ(mutual.size(), 2u);
  EXPECT_EQ(mutual[0].source, 0);
  EXPECT_EQ(mutual[0].target, 0);
  EXPECT_EQ(mutual[1].source, 2);
  EXPECT_EQ(mutual[1].target, 1);
  EXPECT_NEAR(mutual[0].descriptor_distance, 0.1f, 1e-6);
  const auto all = match_descriptors(src, tgt, MatcherConfig{false});
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[1].source, 1);
  EXPECT_EQ(all[1].target, 0);
}

TEST(Matcher, ExactNearestNeighbourInHighDimension) {
  std::mt19937_64 rng(1);
  std::normal_distribution<float> n(0.f, 1.f);
  DescriptorMatrix src(300, 32), tgt(400, 32);
  for (int i = 0; i < src.size(); ++i) src.data()[i] = n(rng);
  for (int i = 0; i < tgt.size(); ++i) tgt.data()[i] = n(rng);
  const auto m = match_descriptors(src, tgt, MatcherConfig{false}, 2);
  ASSERT_EQ(m.size(), 300u);
  for (const auto& c : m) {
    Eigen::Index best;
    (tgt.rowwise() - src.row(c.source)).rowwise().squaredNorm().minCoeff(&best);
    EXPECT_EQ(c.target, best);
  }
}

TEST(Matcher, MismatchedSizesAreAnError) {
  DescriptorMatrix a(2, 3), b(2, 4);
  a.setZero();
  b.setZero();
  EXPECT_THROW(match_descriptors(a, b), InputError);
  EXPECT_TRUE(match_descriptors(DescriptorMatrix(0, 4), b).empty());
}

namespace {

DescriptorMatrix random_unit_rows(int rows, int dim, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0.f, 1.f);
  DescriptorMatrix m(rows, dim);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
  m.rowwise().normalize();
  return m;
}

// Mutual nearest neighbours straight from the definition (brute_force_nearest both ways).
Correspondences brute_force_mutual(const DescriptorMatrix& src, const DescriptorMatrix& tgt) {
  const std::vector<int> s2t = brute_force_nearest(tgt, src);
  const std::vector<int> t2s = brute_force_nearest(src, tgt);
  Correspondences out;
  for (std::size_t s = 0; s < s2t.size(); ++s)
    if (s2t[s] >= 0 && t2s[static_cast<std::size_t>(s2t[s])] == static_cast<int>(s))
      out.push_back({static_cast<int>(s), s2t[s], (src.row(static_cast<Eigen::Index>(s)) - tgt.row(s2t[s])).norm()});
  return out;
}

void expect_same_matches(const Correspondences& got, const Correspondences& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].source, want[i].source) << i;
    EXPECT_EQ(got[i].target, want[i].target) << i;
    EXPECT_NEAR(got[i].descriptor_distance, want[i].descriptor_distance, 1e-5f) << i;
  }
}

}  // namespace

TEST(Matcher, BruteForceDefinitionAgreesWithEigen) {
  const DescriptorMatrix src = random_unit_rows(200, 32, 7), tgt = random_unit_rows(300, 32, 8);
  const std::vector<int> nn = brute_force_nearest(tgt, src);
  for (Eigen::Index i = 0; i < src.rows(); ++i) {
    Eigen::Index best;
    (tgt.rowwise() - src.row(i)).rowwise().squaredNorm().minCoeff(&best);
    EXPECT_EQ(nn[static_cast<std::size_t>(i)], best);
  }
}

TEST(Matcher, MutualMatchesEqualBruteForceOnRandomDescriptors) {
  // Sizes that are not multiples of the product tiles, and 2000 x 2500 so many tiles are involved.
  const DescriptorMatrix src = random_unit_rows(2000, 32, 1), tgt = random_unit_rows(2500, 32, 2);
  expect_same_matches(match_descriptors(src, tgt, {}, 2), brute_force_mutual(src, tgt));
}

TEST(Matcher, NearTiesAndDuplicatesAreDecidedExactly) {
  // Rows that differ from each other by one float ulp, exact duplicates (an all-zero descriptor of many
  // isolated keypoints) and tiny perturbations: the product cannot rank these, the exact distance does.
  DescriptorMatrix src = random_unit_rows(300, 32, 3), tgt = random_unit_rows(400, 32, 4);
  for (int j = 0; j < 40; ++j) tgt.row(100 + j) = tgt.row(10);  // 41 identical rows: more than the nominee slots
  for (int j = 0; j < 20; ++j) {
    tgt.row(200 + j) = src.row(j);
    tgt(200 + j, j % 32) = std::nextafter(tgt(200 + j, j % 32), 2.f);
    tgt.row(220 + j) = src.row(j);
  }
  src.row(50).setZero();
  src.row(51).setZero();
  tgt.row(399).setZero();
  for (int i = 0; i < 30; ++i) src.row(60 + i) = tgt.row(10) * (1.f + 1e-7f * static_cast<float>(i));
  expect_same_matches(match_descriptors(src, tgt, {}, 2), brute_force_mutual(src, tgt));
  const std::vector<int> nn = brute_force_nearest(tgt, src);
  const auto all = match_descriptors(src, tgt, MatcherConfig{false}, 1);
  ASSERT_EQ(all.size(), nn.size());
  for (std::size_t i = 0; i < nn.size(); ++i) EXPECT_EQ(all[i].target, nn[i]) << i;
  EXPECT_EQ(all[60].target, 10);  // the lowest of the 41 identical rows
  // The candidate pass's mutual list equals match_descriptors' on these tied rows too.
  const auto mutual = match_descriptors(src, tgt, {}, 2);
  for (int k = 1; k <= 3; ++k) {
    Correspondences same_pass;
    match_candidates(src, tgt, CandidateConfig{k}, 2, &same_pass);
    expect_identical(same_pass, mutual);
  }
}

TEST(Matcher, ResultDoesNotDependOnThreads) {
  const DescriptorMatrix src = random_unit_rows(1500, 16, 5), tgt = random_unit_rows(1200, 16, 6);
  const auto one = match_descriptors(src, tgt, {}, 1);
  const auto two = match_descriptors(src, tgt, {}, 2);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].source, two[i].source);
    EXPECT_EQ(one[i].target, two[i].target);
    EXPECT_EQ(one[i].descriptor_distance, two[i].descriptor_distance);
  }
}

TEST(Matcher, MutualMatchesEqualBruteForceOnRealFpfhDescriptors) {
  // Real descriptors of a real pair (33-d FPFH histograms, not unit length, many near-duplicates on flat walls).
  const std::string dir = test::source_dir() + "/examples/redkitchen/";
  const Points a = voxel_downsample(load_cloud(dir + "cloud_bin_5.ply").points, 0.05f);
  const Points b = voxel_downsample(load_cloud(dir + "cloud_bin_6.ply").points, 0.05f);
  const Points ka = gather(a, random_keypoint_indices(a.size(), 2000, 1));
  const Points kb = gather(b, random_keypoint_indices(b.size(), 2000, 2));
  const DescriptorMatrix da = compute_fpfh(a, ka, FpfhConfig{}, 2), db = compute_fpfh(b, kb, FpfhConfig{}, 2);
  const auto got = match_descriptors(da, db, {}, 2);
  EXPECT_GT(got.size(), 100u);
  expect_same_matches(got, brute_force_mutual(da, db));
  // The candidate pass's own mutual list is the same list (pairs, order, distances) for k = 1..3.
  for (int k = 1; k <= 3; ++k) {
    Correspondences same_pass;
    match_candidates(da, db, CandidateConfig{k}, 2, &same_pass);
    expect_identical(same_pass, got);
  }
}

TEST(Matcher, CandidatesHoldTheKNearestOfBothDirectionsAndFlagTheMutualOnes) {
  const DescriptorMatrix src = random_unit_rows(300, 32, 11), tgt = random_unit_rows(350, 32, 12);
  const auto cand = match_candidates(src, tgt, CandidateConfig{3}, 2);
  const auto mutual = match_descriptors(src, tgt, {}, 2);
  std::size_t flagged = 0;
  for (const auto& c : cand) flagged += c.mutual;
  EXPECT_EQ(flagged, mutual.size());
  // The optional mutual list of the same pass is match_descriptors' exactly (the Registrar takes both from
  // one pass when MAC verifies over the top-k candidates); k > 3 is refused.
  for (int k = 1; k <= 3; ++k) {
    Correspondences same_pass;
    match_candidates(src, tgt, CandidateConfig{k}, 1, &same_pass);
    expect_identical(same_pass, mutual);
  }
  Correspondences none;
  EXPECT_THROW(match_candidates(src, tgt, CandidateConfig{4}, 1, &none), InputError);
  for (const auto& m : mutual) {
    const auto it = std::find_if(cand.begin(), cand.end(), [&](const Candidate& c) {
      return c.match.source == m.source && c.match.target == m.target;
    });
    ASSERT_NE(it, cand.end());
    EXPECT_TRUE(it->mutual);
    EXPECT_EQ(it->rank_source, 0);
    EXPECT_EQ(it->rank_target, 0);
    EXPECT_LT(it->ratio, 1.f);
  }
  // Every source row's 3 nearest targets (by the definition) are present with their ranks.
  for (Eigen::Index s = 0; s < src.rows(); s += 37) {
    std::vector<std::pair<float, int>> d;
    for (Eigen::Index t = 0; t < tgt.rows(); ++t) d.emplace_back((src.row(s) - tgt.row(t)).squaredNorm(), t);
    std::sort(d.begin(), d.end());
    for (int k = 0; k < 3; ++k) {
      const auto it = std::find_if(cand.begin(), cand.end(), [&](const Candidate& c) {
        return c.match.source == s && c.match.target == d[static_cast<std::size_t>(k)].second;
      });
      ASSERT_NE(it, cand.end()) << s << " " << k;
      EXPECT_EQ(it->rank_source, k);
    }
  }
  EXPECT_EQ(to_correspondences(cand).size(), cand.size());
  EXPECT_THROW(match_candidates(src, tgt, CandidateConfig{0}), InputError);
  // Unique pairs, sorted by source.
  for (std::size_t i = 1; i < cand.size(); ++i) {
    EXPECT_LE(cand[i - 1].match.source, cand[i].match.source);
    if (cand[i - 1].match.source == cand[i].match.source) {
      EXPECT_NE(cand[i - 1].match.target, cand[i].match.target);
    }
  }
}
