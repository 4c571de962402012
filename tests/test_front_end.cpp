// SPDX-License-Identifier: BSD-3-Clause
// The two SCNN patch front ends (spheroid_generator.hpp): the cell-grid index, the fast sampler, the
// polynomial angles, and the fast front end against the reference one.
#include <spherenet/features/patch_extractor.hpp>
#include <spherenet/features/spherical_voxelizer.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/cell_index.hpp>
#include <spherenet/points/keypoints.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <numeric>
#include <random>
#include <set>

#include "test_helpers.hpp"

using namespace spherenet;
using namespace spherenet::test;

namespace {

// A scan-like surface: a wavy 2 x 2 m floor and a wall, ~3 mm spacing, in metres.
Points scan_like(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points pts;
  for (int i = 0; i < n; ++i) {
    const float a = u(rng), b = u(rng);
    if (i % 3 == 0)
      pts.emplace_back(a, 1.f, 0.5f + 0.5f * b);  // wall
    else
      pts.emplace_back(a, b, 0.05f * std::sin(4.f * a) * std::cos(3.f * b));
  }
  return pts;
}

using Sampler = void (*)(const std::vector<int>&, int, int, std::uint64_t, std::vector<int>&);

void check_sampling_rule(Sampler sample) {
  std::vector<int> nb(5000);
  std::iota(nb.begin(), nb.end(), 100);
  std::vector<int> out, again;
  sample(nb, 2048, 4321, 9, out);
  ASSERT_EQ(out.size(), 2048u);
  EXPECT_EQ(std::set<int>(out.begin(), out.end()).size(), 2048u);  // without replacement
  EXPECT_NE(std::find(out.begin(), out.end(), 4321), out.end());   // the keypoint's point is kept
  sample(nb, 2048, 4321, 9, again);
  EXPECT_EQ(out, again);
  sample(nb, 2048, 4321, 10, again);
  EXPECT_NE(out, again);
  // Fewer neighbours: 14 or 15 copies of each of 7, 2 of them topped up.
  const std::vector<int> few = {3, 8, 15, 16, 23, 42, 77};
  sample(few, 100, 3, 1, out);
  ASSERT_EQ(out.size(), 100u);
  std::map<int, int> count;
  for (int i : out) ++count[i];
  int extra = 0;
  for (int i : few) {
    ASSERT_TRUE(count[i] == 14 || count[i] == 15) << i;
    extra += count[i] == 15;
  }
  EXPECT_EQ(extra, 2);
  sample({}, 64, -1, 5, out);
  EXPECT_TRUE(out.empty());
}

std::uint64_t fnv1a(const std::vector<float>& v) {
  std::uint64_t h = 1469598103934665603ull;
  const auto* b = reinterpret_cast<const unsigned char*>(v.data());
  for (std::size_t i = 0; i < v.size() * sizeof(float); ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

}  // namespace

TEST(CellIndex, BallIsExactlyThePointsStrictlyWithinTheRadius) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(-3.f, 2.f);  // negative cell coordinates too
  Points cloud;
  for (int i = 0; i < 20000; ++i) cloud.emplace_back(u(rng), u(rng), 0.3f * u(rng));
  for (const float cell : {0.3f, 0.17f, 1.0f}) {
    const CellIndex index(cloud, cell);
    ASSERT_EQ(index.sorted().size(), cloud.size());
    std::vector<int> ids;
    std::vector<float> d2;
    for (int k = 0; k < 20; ++k) {
      const Point q = k < 18 ? cloud[static_cast<std::size_t>(k) * 997] : Point(9.f, 9.f, 9.f);
      index.ball(q, 0.3f, ids, d2);
      ASSERT_EQ(ids.size(), d2.size());
      std::vector<int> found;
      for (std::size_t i = 0; i < ids.size(); ++i) {
        const int orig = index.original(ids[i]);
        EXPECT_EQ(index.sorted()[static_cast<std::size_t>(ids[i])], cloud[static_cast<std::size_t>(orig)]);
        EXPECT_FLOAT_EQ(d2[i], (cloud[static_cast<std::size_t>(orig)] - q).squaredNorm());
        found.push_back(orig);
      }
      std::sort(found.begin(), found.end());
      std::vector<int> brute;
      for (std::size_t i = 0; i < cloud.size(); ++i)
        if ((cloud[i] - q).squaredNorm() < 0.09f) brute.push_back(static_cast<int>(i));
      EXPECT_EQ(found, brute) << "cell " << cell << " query " << k;
    }
  }
}

TEST(CellIndex, SortsByPackedCellKeepingTheInputOrderInsideACell) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(-3.f, 2.f);
  Points cloud;
  for (int i = 0; i < 5000; ++i) cloud.emplace_back(u(rng), u(rng), u(rng));
  // Cells as far apart as the index allows (~1e6 cells each way), and a cloud in one cell.
  cloud.emplace_back(-1048.5f, 1048.5f, -1048.5f);
  cloud.emplace_back(1048.5f, -1048.5f, 1048.5f);
  for (const auto& grid : {std::make_pair(cloud, 0.3f), std::make_pair(cloud, 1e-3f),
                           std::make_pair(Points(40, Point(0.1f, 0.1f, 0.1f)), 0.3f)}) {
    const Points& points = grid.first;
    const float cell = grid.second;
    std::vector<std::uint64_t> keys;
    for (const Point& p : points) keys.push_back(pack(cell_key(p, 1.f / cell)));
    std::vector<int> expected(points.size());
    std::iota(expected.begin(), expected.end(), 0);
    std::stable_sort(expected.begin(), expected.end(),
                     [&](int a, int b) { return keys[std::size_t(a)] < keys[std::size_t(b)]; });
    const CellIndex index(points, cell);
    for (std::size_t i = 0; i < points.size(); ++i) ASSERT_EQ(index.original(int(i)), expected[i]) << cell << " " << i;
  }
}

TEST(CellIndex, RejectsBadInput) {
  EXPECT_THROW(CellIndex(Points{}, 0.3f), InputError);
  const Points one{Point(0.f, 0.f, 0.f)};
  EXPECT_THROW(CellIndex(one, 0.f), InputError);
  EXPECT_THROW(CellIndex(one, std::nanf("")), InputError);
  EXPECT_THROW(CellIndex(Points{Point(1e9f, 0.f, 0.f)}, 1e-3f), InputError);  // too many cells
}

TEST(PatchSampling, BothSamplersFollowTheSameRule) {
  check_sampling_rule(&sample_patch_indices);
  check_sampling_rule(&sample_patch_indices_fast);
}

TEST(Voxelizer, PolynomialAnglesGiveTheLibmGridWithinRounding) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  Points pts;
  while (pts.size() < 20000) {
    const Point p(u(rng), u(rng), u(rng));
    if (p.norm() < 0.3f) pts.push_back(p);
  }
  // The awkward directions: both poles, the axes, the azimuth seam at phi = 0 / 2 pi from both sides.
  for (const Point& p : {Point(0.f, 0.f, 0.1f), Point(0.f, 0.f, -0.1f), Point(0.1f, 0.f, 0.f), Point(-0.1f, 0.f, 0.f),
                         Point(0.f, 0.1f, 0.f), Point(0.f, -0.1f, 0.f), Point(0.1f, -1e-7f, 0.02f),
                         Point(0.1f, 1e-7f, -0.02f), Point(0.f, 0.f, 0.f)})
    pts.push_back(p);
  const VoxelConfig c;
  const auto libm = SphericalVoxelizer(c).voxelize(pts);
  const auto poly = SphericalVoxelizer(c, SphericalVoxelizer::Angles::Polynomial).voxelize(pts);
  double mass = 0.0, l1 = 0.0, poly_mass = 0.0;
  for (std::size_t i = 0; i < libm.size(); ++i) {
    mass += libm[i];
    poly_mass += poly[i];
    l1 += std::abs(libm[i] - poly[i]);
  }
  EXPECT_NEAR(poly_mass, static_cast<double>(pts.size()), 0.05);
  // 2e-7 rad of angle error moves ~1e-6 of a bin's vote per point.
  EXPECT_LT(l1 / mass, 1e-5);
}

TEST(Spheroids, FastFrontEndIsIdenticalForAnyThreadCountAndLikeTheReference) {
  const Points cloud = scan_like(60000, 5);
  const Points keypoints = gather(cloud, random_keypoint_indices(cloud.size(), 300, 7));
  SpheroidConfig fast;
  fast.front_end = FrontEnd::Fast;
  fast.points_per_patch = 512;
  SpheroidConfig reference = fast;
  reference.front_end = FrontEnd::Reference;
  std::vector<float> one, two, three, ref;
  compute_spheroids(cloud, keypoints, fast, 42, one, 1);
  compute_spheroids(cloud, keypoints, fast, 42, two, 2);
  compute_spheroids(cloud, keypoints, fast, 42, three, 3);
  EXPECT_EQ(one, two);
  EXPECT_EQ(one, three);
  compute_spheroids(cloud, keypoints, reference, 42, ref, 2);
  ASSERT_EQ(ref.size(), one.size());
  const std::size_t g = static_cast<std::size_t>(fast.voxel.grid_size());
  // Every patch keeps its mass (points_per_patch votes). The two front ends draw different random
  // samples of the same ball with the same LRF rule, so the fast grids differ from the reference ones
  // by sampling noise only: no more than the reference differs from itself under another seed.
  std::vector<float> ref_other_seed;
  compute_spheroids(cloud, keypoints, reference, 43, ref_other_seed, 2);
  const auto mean_l1 = [&](const std::vector<float>& a, const std::vector<float>& b) {
    std::vector<double> ma(g, 0.0), mb(g, 0.0);
    for (std::size_t k = 0; k < keypoints.size(); ++k)
      for (std::size_t i = 0; i < g; ++i) {
        ma[i] += a[k * g + i];
        mb[i] += b[k * g + i];
      }
    double l1 = 0.0;
    for (std::size_t i = 0; i < g; ++i) l1 += std::abs(ma[i] - mb[i]);
    return l1 / (512.0 * static_cast<double>(keypoints.size()));
  };
  for (std::size_t k = 0; k < keypoints.size(); ++k)
    EXPECT_NEAR(
        std::accumulate(one.begin() + static_cast<long>(k * g), one.begin() + static_cast<long>((k + 1) * g), 0.0),
        512.0, 0.05)
        << k;
  const double noise_floor = mean_l1(ref, ref_other_seed);
  EXPECT_LT(mean_l1(one, ref), 1.25 * noise_floor) << "noise floor " << noise_floor;
  EXPECT_NE(one, ref);  // not the same bits: another random sample
  // Another seed, another sample.
  std::vector<float> other;
  compute_spheroids(cloud, keypoints, fast, 43, other, 2);
  EXPECT_NE(one, other);
}

TEST(Spheroids, FastFrontEndHandlesIsolatedKeypointsAndSmallClouds) {
  const Points cloud = scan_like(50, 3);
  const Points keypoints{cloud[0], Point(50.f, 50.f, 50.f)};  // the second has no neighbour
  SpheroidConfig fast;
  fast.front_end = FrontEnd::Fast;
  std::vector<float> grids;
  compute_spheroids(cloud, keypoints, fast, 1, grids, 2);
  const std::size_t g = static_cast<std::size_t>(fast.voxel.grid_size());
  ASSERT_EQ(grids.size(), 2 * g);
  EXPECT_NEAR(std::accumulate(grids.begin(), grids.begin() + static_cast<long>(g), 0.0), 2048.0, 0.05);
  EXPECT_TRUE(std::all_of(grids.begin() + static_cast<long>(g), grids.end(), [](float v) { return v == 0.f; }));
  EXPECT_THROW(compute_spheroids(Points{}, keypoints, fast, 1, grids, 1), InputError);
}

// The describer runs the generator a chunk at a time into one reused buffer: chunks, each seeded by its
// first keypoint's place, give one call's grids, and a keypoint without neighbours gets zeros over whatever
// the buffer held.
TEST(Spheroids, ChunksOfOneGeneratorGiveOneCallsGrids) {
  const Points cloud = scan_like(20000, 4);
  Points keypoints = gather(cloud, random_keypoint_indices(cloud.size(), 70, 3));
  keypoints[33] = Point(50.f, 50.f, 50.f);
  for (const FrontEnd front_end : {FrontEnd::Fast, FrontEnd::Reference}) {
    SpheroidConfig config;
    config.front_end = front_end;
    config.points_per_patch = 256;
    std::vector<float> whole;
    compute_spheroids(cloud, keypoints, config, 9, whole, 2);
    const SpheroidGenerator generator(cloud, config, 2);
    const std::size_t g = generator.grid_size();
    std::vector<float> chunked(whole.size()), buffer(16 * g);
    for (std::size_t at = 0; at < keypoints.size(); at += 16) {
      const std::size_t count = std::min<std::size_t>(16, keypoints.size() - at);
      std::fill(buffer.begin(), buffer.end(), 7.f);
      generator.compute(keypoints.data() + at, count, 9, at, buffer.data());
      std::copy(buffer.begin(), buffer.begin() + static_cast<long>(count * g),
                chunked.begin() + static_cast<long>(at * g));
    }
    EXPECT_EQ(chunked, whole);
    EXPECT_TRUE(std::all_of(whole.begin() + static_cast<long>(33 * g), whole.begin() + static_cast<long>(34 * g),
                            [](float v) { return v == 0.f; }));
  }
}

// The reference front end must keep the grids every published number was measured with (the speed
// work changed its loops, not its arithmetic): a fixed hash of 300 patches of a real fragment.
TEST(Spheroids, ReferenceFrontEndKeepsItsGridsBitForBit) {
  const std::string path = mini_fragment(5);
  if (!exists(path)) {
    if (data_required()) FAIL() << "missing " << path;
    GTEST_SKIP() << "3dmatch-mini not found";
  }
#if defined(__x86_64__)
  // glibc's libm picks its acosf/atan2f code paths by CPU features; the hash was recorded on an AVX-512 +
  // FMA machine (this project's development and CI machine type).
  if (!__builtin_cpu_supports("avx512f") || !__builtin_cpu_supports("fma"))
    GTEST_SKIP() << "reference hash recorded on an AVX-512 + FMA CPU";
#endif
  const LoadedCloud c = load_cloud(path);
  const Points keypoints = gather(c.points, random_keypoint_indices(c.points.size(), 300, 42));
  SpheroidConfig reference;
  reference.front_end = FrontEnd::Reference;
  std::vector<float> grids;
  compute_spheroids(c.points, keypoints, reference, 42, grids, 2);
  EXPECT_EQ(fnv1a(grids), 0x0a5720ad4ad4fb15ull) << std::hex << fnv1a(grids);
}
