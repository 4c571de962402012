// SPDX-License-Identifier: BSD-3-Clause
// Training-data export: patch pairs from a GT pair, and the .npy shard writer.
#include <spherenet/training/patch_pairs.hpp>
#include <spherenet/util/npy.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <numeric>
#include <random>

using namespace spherenet;

namespace {

// A bumpy surface patch of 2 x 2 m, densely sampled.
Points surface(std::uint64_t seed, int n) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points pts;
  for (int i = 0; i < n; ++i) {
    const float x = u(rng), y = u(rng);
    pts.emplace_back(x, y, 0.2f * std::sin(3.f * x) * std::cos(2.f * y));
  }
  return pts;
}

}  // namespace

TEST(TrainingExport, PositivesCorrespondToAnchorsUnderTheGroundTruth) {
  std::mt19937_64 rng(5);
  const Eigen::Matrix4d T_target_source = test::random_rigid(rng, 1.0);
  const Points target = surface(1, 40000);
  // The source is another sampling of the same surface, expressed in its own frame.
  const Points source = test::transform_points(surface(2, 40000), T_target_source.inverse());
  PatchPairConfig cfg;
  cfg.patches_per_pair = 40;
  const PatchPairs pp = sample_patch_pairs(target, source, T_target_source, cfg, 9, 2);
  ASSERT_EQ(pp.count, 40);
  ASSERT_EQ(pp.grid_size, 15 * 20 * 40);
  ASSERT_EQ(pp.anchors.size(), 40u * pp.grid_size);
  ASSERT_EQ(pp.positives.size(), pp.anchors.size());
  for (int k = 0; k < pp.count; ++k) {
    // Each grid holds one patch of 2048 points.
    const float* a = pp.anchors.data() + static_cast<std::size_t>(k) * pp.grid_size;
    EXPECT_NEAR(std::accumulate(a, a + pp.grid_size, 0.f), 2048.f, 0.5f);
    // Anchors keep their spacing (in-batch negatives must not be true matches).
    for (int j = 0; j < k; ++j) EXPECT_GE((pp.anchor_points[k] - pp.anchor_points[j]).norm(), cfg.min_anchor_spacing);
  }
  // Same seed, same data; another seed, other anchors.
  const PatchPairs again = sample_patch_pairs(target, source, T_target_source, cfg, 9, 1);
  EXPECT_EQ(again.anchors, pp.anchors);
  EXPECT_EQ(again.positives, pp.positives);
  const PatchPairs other = sample_patch_pairs(target, source, T_target_source, cfg, 10, 2);
  EXPECT_NE(other.anchor_points[0], pp.anchor_points[0]);
  // A wrong pose leaves (almost) no overlap within the match distance: few or no anchors.
  Eigen::Matrix4d wrong = T_target_source;
  wrong(2, 3) += 1.0;
  EXPECT_LT(sample_patch_pairs(target, source, wrong, cfg, 9, 2).count, 5);
}

TEST(TrainingExport, DistancesScaleWithTheRadius) {
  PatchPairConfig at_reference;
  scale_patch_distances(at_reference, 0.30f);  // the defaults are set for R = 0.30 m: unchanged
  const PatchPairConfig defaults;
  EXPECT_EQ(at_reference.match_distance, defaults.match_distance);
  EXPECT_EQ(at_reference.min_anchor_spacing, defaults.min_anchor_spacing);
  EXPECT_EQ(at_reference.augment.gaussian_sigma_max, defaults.augment.gaussian_sigma_max);
  EXPECT_EQ(at_reference.augment.density_voxel_min, defaults.augment.density_voxel_min);
  PatchPairConfig street;
  scale_patch_distances(street, 2.0f);
  EXPECT_FLOAT_EQ(street.spheroid.radius, 2.0f);
  EXPECT_NEAR(street.match_distance, 0.025 * 2.0 / 0.3, 1e-6);
  EXPECT_NEAR(street.min_anchor_spacing, 0.10 * 2.0 / 0.3, 1e-6);
  EXPECT_NEAR(street.augment.depth_sigma_max, 0.03 * 2.0 / 0.3, 1e-6);  // float ratio
  EXPECT_NEAR(street.augment.outlier_sigma, 0.5 * 2.0 / 0.3, 1e-5);
  EXPECT_NEAR(street.augment.sigma_min, 0.002 * 2.0 / 0.3, 1e-7);
  EXPECT_EQ(street.patches_per_pair, defaults.patches_per_pair);  // counts do not scale

  // The same scene 20x larger cut at 20x the radius gives the same grids: the cut is scale-free.
  std::mt19937_64 rng(5);
  const Eigen::Matrix4d T = test::random_rigid(rng, 1.0);
  const Points target = surface(1, 20000), source = test::transform_points(surface(2, 20000), T.inverse());
  auto scaled = [](Points pts, float k) {
    for (auto& p : pts) p *= k;
    return pts;
  };
  Eigen::Matrix4d T_big = T;
  T_big.topRightCorner<3, 1>() *= 20.0;
  PatchPairConfig small_cfg, big_cfg;
  small_cfg.patches_per_pair = big_cfg.patches_per_pair = 12;
  scale_patch_distances(big_cfg, 6.0f);
  const PatchPairs small = sample_patch_pairs(target, source, T, small_cfg, 4, 1);
  const PatchPairs big = sample_patch_pairs(scaled(target, 20.f), scaled(source, 20.f), T_big, big_cfg, 4, 1);
  ASSERT_EQ(small.count, 12);
  ASSERT_EQ(big.count, small.count);
  for (int k = 0; k < small.count; ++k) EXPECT_LT((big.anchor_points[k] - 20.f * small.anchor_points[k]).norm(), 1e-3f);
  double diff = 0.0, total = 0.0;
  for (std::size_t i = 0; i < small.anchors.size(); ++i) {
    diff += std::abs(big.anchors[i] - small.anchors[i]);
    total += small.anchors[i];
  }
  EXPECT_LT(diff / total, 0.01);  // float rounding may move a rare vote to the next bin
}

TEST(TrainingExport, AugmentationIsSeededAndOptional) {
  const Points cloud = surface(3, 5000);
  Augmentation off;
  EXPECT_EQ(augment_fragment(cloud, off, 1), cloud);
  Augmentation on;
  on.probability = 1.0;
  const Points a = augment_fragment(cloud, on, 7), b = augment_fragment(cloud, on, 7);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, cloud);
}

TEST(TrainingExport, NpyHeaderAndPayload) {
  const auto dir = test::temp_dir("npy", "w");
  const std::vector<float> data = {0.f, 1.f, -2.5f, 65504.f, 0.5f, 3.f};
  write_npy((dir / "h.npy").string(), data, {2, 3}, true);
  write_npy((dir / "f.npy").string(), data, {2, 3}, false);
  write_npy_int32((dir / "i.npy").string(), {1, 2, 3}, {3});
  for (const char* name : {"h.npy", "f.npy", "i.npy"}) {
    const std::string s = test::slurp(dir / name);
    ASSERT_GT(s.size(), 10u);
    EXPECT_EQ(s.substr(0, 6), "\x93NUMPY");
    const std::size_t header_len = static_cast<unsigned char>(s[8]) | (static_cast<unsigned char>(s[9]) << 8);
    EXPECT_EQ((10 + header_len) % 64, 0u) << name;  // payload aligned as the format asks
    const std::string header = s.substr(10, header_len);
    EXPECT_EQ(header.back(), '\n');
    const std::size_t payload = s.size() - 10 - header_len;
    if (std::string(name) == "h.npy") {
      EXPECT_NE(header.find("'<f2'"), std::string::npos);
      EXPECT_NE(header.find("(2,3)"), std::string::npos) << header;
      EXPECT_EQ(payload, 12u);
      // float16 1.0 = 0x3C00, little endian.
      EXPECT_EQ(static_cast<unsigned char>(s[10 + header_len + 2]), 0x00);
      EXPECT_EQ(static_cast<unsigned char>(s[10 + header_len + 3]), 0x3C);
    } else if (std::string(name) == "f.npy") {
      EXPECT_NE(header.find("'<f4'"), std::string::npos);
      EXPECT_EQ(payload, 24u);
    } else {
      EXPECT_NE(header.find("'<i4'"), std::string::npos);
      EXPECT_NE(header.find("(3,)"), std::string::npos) << header;
      EXPECT_EQ(payload, 12u);
    }
  }
  EXPECT_THROW(write_npy((dir / "bad.npy").string(), data, {4, 2}, false), InputError);
  std::filesystem::remove_all(dir);
}
