// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/matcher.hpp>

#include <gtest/gtest.h>

#include <random>

using namespace spherenet;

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
