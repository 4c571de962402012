// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/patch_extractor.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <random>
#include <set>

using namespace spherenet;

TEST(PatchSampling, MoreNeighboursThanNeededGivesADistinctSubsetWithTheKeypoint) {
  std::vector<int> nb(5000);
  std::iota(nb.begin(), nb.end(), 100);
  std::vector<int> out;
  sample_patch_indices(nb, 2048, 4321, 9, out);
  ASSERT_EQ(out.size(), 2048u);
  EXPECT_EQ(std::set<int>(out.begin(), out.end()).size(), 2048u);  // without replacement
  EXPECT_NE(std::find(out.begin(), out.end(), 4321), out.end());
  for (int i : out) EXPECT_TRUE(i >= 100 && i < 5100);
  std::vector<int> again;
  sample_patch_indices(nb, 2048, 4321, 9, again);
  EXPECT_EQ(out, again);  // same seed, same sample
  sample_patch_indices(nb, 2048, 4321, 10, again);
  EXPECT_NE(out, again);
}

TEST(PatchSampling, FewerNeighboursAreRepeatedThenTopUpWithoutReplacement) {
  std::vector<int> nb = {3, 8, 15, 16, 23, 42, 77};  // n = 7, P = 100 -> 14 copies each + 2 extra
  std::vector<int> out;
  sample_patch_indices(nb, 100, 3, 1, out);
  ASSERT_EQ(out.size(), 100u);
  std::map<int, int> count;
  for (int i : out) ++count[i];
  int extra = 0;
  for (int i : nb) {
    ASSERT_TRUE(count[i] == 14 || count[i] == 15) << i << ": " << count[i];
    extra += count[i] == 15;
  }
  EXPECT_EQ(extra, 2);
  EXPECT_EQ(count.size(), nb.size());
}

TEST(PatchSampling, ExactlyEnoughAndEmpty) {
  std::vector<int> nb(64);
  std::iota(nb.begin(), nb.end(), 0);
  std::vector<int> out;
  sample_patch_indices(nb, 64, -1, 5, out);
  std::sort(out.begin(), out.end());
  EXPECT_EQ(out, nb);
  sample_patch_indices({}, 64, -1, 5, out);
  EXPECT_TRUE(out.empty());
}

TEST(PatchExtractor, NeighboursAreExactlyThePointsWithinTheRadius) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points cloud;
  for (int i = 0; i < 20000; ++i) cloud.emplace_back(u(rng), u(rng), u(rng));
  const PatchExtractor ex(cloud, PatchConfig{0.3f, 256});
  Patch patch;
  for (int k = 0; k < 10; ++k) {
    const Point kp = cloud[static_cast<std::size_t>(k * 997)];
    ex.extract(kp, 1234u + k, patch);
    std::vector<int> brute;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if ((cloud[i] - kp).squaredNorm() <= 0.09f) brute.push_back(static_cast<int>(i));
    std::vector<int> found = patch.neighbours;
    std::sort(found.begin(), found.end());
    EXPECT_EQ(found, brute);
    ASSERT_EQ(patch.sampled.size(), 256u);
    EXPECT_NE(std::find(patch.sampled.begin(), patch.sampled.end(), k * 997), patch.sampled.end());
  }
  // Same query, same seed: the same patch (reproducible without sorting).
  Patch again;
  ex.extract(cloud[5], 99, patch);
  ex.extract(cloud[5], 99, again);
  EXPECT_EQ(patch.sampled, again.sampled);
  // A keypoint far from the cloud has no neighbours and an empty sample.
  ex.extract(Point(10.f, 10.f, 10.f), 1, patch);
  EXPECT_TRUE(patch.neighbours.empty());
  EXPECT_TRUE(patch.sampled.empty());
}
