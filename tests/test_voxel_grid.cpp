// SPDX-License-Identifier: BSD-3-Clause
// Voxel-grid downsampling, and the keypoint copy that leaves out the voxels of stray points.
#include <spherenet/points/voxel_grid.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "test_helpers.hpp"

using namespace spherenet;

namespace {

std::size_t off_plane(const Points& p) {
  std::size_t n = 0;
  for (const auto& q : p) n += std::abs(q.z()) > 0.01f;
  return n;
}

// voxel_downsample by its definition: the voxels in (x, y, z) index order, each the mean (in double) of its
// points in point order.
Points reference_downsample(const Points& points, float voxel) {
  std::map<std::array<std::int64_t, 3>, std::vector<std::size_t>> voxels;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point& p = points[i];
    voxels[{static_cast<std::int64_t>(std::floor(p.x() * (1.f / voxel))),
            static_cast<std::int64_t>(std::floor(p.y() * (1.f / voxel))),
            static_cast<std::int64_t>(std::floor(p.z() * (1.f / voxel)))}]
        .push_back(i);
  }
  Points out;
  for (const auto& [key, members] : voxels) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i : members) sum += points[i].cast<double>();
    out.push_back((sum / static_cast<double>(members.size())).cast<float>());
  }
  return out;
}

}  // namespace

TEST(VoxelGrid, EqualsItsDefinitionBitForBitOnEitherSortingPath) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-3.f, 3.f);
  Points cloud(20000);
  for (auto& p : cloud) p = {u(rng), u(rng), 0.5f * u(rng)};
  for (float voxel : {0.05f, 0.3f, 10.f}) {  // packed keys (radix sort), down to one voxel
    const Points expected = reference_downsample(cloud, voxel);
    const Points got = voxel_downsample(cloud, voxel);
    ASSERT_EQ(got.size(), expected.size()) << voxel;
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], expected[i]) << voxel << " " << i;
  }
  // Voxel indices over 2^40 on each axis do not pack into 64 bits: the comparison sort, same result.
  Points far = {{-1e6f, 2e6f, 3e6f}, {1e6f, -2e6f, -3e6f}, {1e6f, -2e6f, -3e6f}, {0.f, 0.f, 0.f}, {-1e6f, 2e6f, 3e6f}};
  const Points expected = reference_downsample(far, 1e-6f);
  const Points got = voxel_downsample(far, 1e-6f);
  ASSERT_EQ(got.size(), 3u);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], expected[i]) << i;
}

TEST(VoxelGrid, OneCentroidPerOccupiedVoxelInVoxelOrder) {
  const Points p = {{0.01f, 0.01f, 0.01f}, {0.2f, 0.f, 0.f}, {0.03f, 0.03f, 0.03f}, {-0.01f, 0.f, 0.f}};
  const Points out = voxel_downsample(p, 0.05f);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_FLOAT_EQ(out[0].x(), -0.01f);  // voxel (-1, 0, 0) first
  EXPECT_TRUE(out[1].isApprox(Point(0.02f, 0.02f, 0.02f)));
  EXPECT_FLOAT_EQ(out[2].x(), 0.2f);
  EXPECT_EQ(voxel_downsample(p, 0.f).size(), p.size());  // <= 0 copies
  EXPECT_THROW(voxel_downsample(p, std::nanf("")), InputError);
}

TEST(VoxelGrid, StrayVoxelThresholdIsHalfTheTypicalOccupancyWithinOneToThree) {
  EXPECT_EQ(stray_voxel_min_points(0), 1);
  EXPECT_EQ(stray_voxel_min_points(1), 1);
  EXPECT_EQ(stray_voxel_min_points(3), 1);
  EXPECT_EQ(stray_voxel_min_points(4), 2);
  EXPECT_EQ(stray_voxel_min_points(5), 2);
  EXPECT_EQ(stray_voxel_min_points(6), 3);
  EXPECT_EQ(stray_voxel_min_points(1000), 3);
}

TEST(VoxelGrid, StrayPointsOfADenseCloudAreNotKeypointVoxels) {
  // 1 cm spacing, 5 cm voxels: 25 points per surface voxel; 5% of the points thrown 0.5 m (Noise 3).
  const Points noisy = test::plane_with_strays(0.01f, 0.05, 0.5, 7);
  const Points every = voxel_downsample(noisy, 0.05f);
  // Why the filter exists: alone in their voxels, the strays are most of the plain voxel copy.
  EXPECT_GT(off_plane(every), every.size() / 2);
  const SurfaceVoxels s = voxel_downsample_surface(noisy, 0.05f);
  EXPECT_GE(s.typical_occupancy, 20u);
  EXPECT_EQ(s.min_points, 3);
  EXPECT_EQ(s.points.size() + s.dropped_voxels, every.size());
  EXPECT_EQ(off_plane(s.points), 0u);
  EXPECT_EQ(s.points.size(), 400u);  // every surface voxel kept (each lost at most 5 of its 25 points)
  // min_points 1 is the plain copy; an explicit count is used as given.
  const SurfaceVoxels all = voxel_downsample_surface(noisy, 0.05f, 1);
  EXPECT_EQ(all.points, every);
  EXPECT_EQ(voxel_downsample_surface(noisy, 0.05f, 30).points.size(), 0u);
  EXPECT_THROW(voxel_downsample_surface(noisy, 0.05f, -1), InputError);
}

TEST(VoxelGrid, ACloudAtTheGridsResolutionKeepsEveryVoxel) {
  // One point per voxel (a cloud already voxelised at 5 cm, or a sparse scan): nothing to tell strays by.
  const Points sparse = test::plane_with_strays(0.05f, 0.05, 0.5, 7);
  const SurfaceVoxels s = voxel_downsample_surface(sparse, 0.05f);
  EXPECT_EQ(s.typical_occupancy, 1u);
  EXPECT_EQ(s.min_points, 1);
  EXPECT_EQ(s.dropped_voxels, 0u);
  EXPECT_EQ(s.points, voxel_downsample(sparse, 0.05f));
  EXPECT_TRUE(voxel_downsample_surface(Points{}, 0.05f).points.empty());
}

TEST(VoxelGrid, TheSurfaceCopyKeepsEveryVoxelFromTheSameSortWhenAsked) {
  const Points cloud = test::plane_with_strays(0.01f, 0.05, 0.5, 5);
  const SurfaceVoxels plain = voxel_downsample_surface(cloud, 0.05f);
  EXPECT_TRUE(plain.every_voxel.empty());
  for (const int min_points : {0, 1, 3}) {
    const SurfaceVoxels s = voxel_downsample_surface(cloud, 0.05f, min_points, true);
    EXPECT_EQ(s.points, voxel_downsample_surface(cloud, 0.05f, min_points).points);
    EXPECT_EQ(s.every_voxel, voxel_downsample(cloud, 0.05f));
  }
}
