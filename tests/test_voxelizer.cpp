// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/spherical_voxelizer.hpp>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numeric>
#include <random>

using namespace spherenet;

namespace {

constexpr float kPi = 3.14159265358979f;

Points random_ball(int n, float radius, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-radius, radius);
  Points pts;
  while (static_cast<int>(pts.size()) < n) {
    Point p(u(rng), u(rng), u(rng));
    if (p.norm() <= radius) pts.push_back(p);
  }
  return pts;
}

float sum(const std::vector<float>& g) { return std::accumulate(g.begin(), g.end(), 0.f); }

// Index into the [r][theta][phi] grid.
int at(const VoxelConfig& c, int r, int t, int p) { return (r * c.n_theta + t) * c.n_phi + p; }

// A point with given spherical coordinates.
Point spherical(float r, float theta, float phi) {
  return Point(r * std::sin(theta) * std::cos(phi), r * std::sin(theta) * std::sin(phi), r * std::cos(theta));
}

}  // namespace

TEST(Voxelizer, MassIsConservedAndOutsidePointsDropped) {
  const SphericalVoxelizer vox;
  Points pts = random_ball(3000, 0.30f, 1);
  pts.push_back(Point(0.f, 0.f, 0.f));    // the keypoint itself
  pts.push_back(Point(0.f, 0.f, 0.2f));   // on the z axis
  pts.push_back(Point(0.30f, 0.f, 0.f));  // exactly on the sphere: kept
  const auto g = vox.voxelize(pts);
  EXPECT_NEAR(sum(g), static_cast<float>(pts.size()), 1e-2);
  Points outside = pts;
  outside.push_back(Point(0.31f, 0.f, 0.f));
  outside.push_back(Point(1.f, 1.f, 1.f));
  EXPECT_NEAR(sum(vox.voxelize(outside)), static_cast<float>(pts.size()), 1e-2);
  for (float v : g) EXPECT_GE(v, 0.f);
}

TEST(Voxelizer, MsfChannelsAreRadialSumsOfThePlainGrid) {
  VoxelConfig plain_cfg;
  VoxelConfig msf_cfg;
  msf_cfg.msf = true;
  const Points pts = random_ball(2048, 0.30f, 2);
  const auto plain = SphericalVoxelizer(plain_cfg).voxelize(pts);
  const auto msf = SphericalVoxelizer(msf_cfg).voxelize(pts);
  ASSERT_EQ(msf.size(), static_cast<std::size_t>(3 * 5 * 20 * 40));
  const int plane = 20 * 40;
  for (int k = 0; k < plane; k += 37) {
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(msf[(0 * 5 + i) * plane + k], plain[i * plane + k], 1e-5);
      EXPECT_NEAR(msf[(1 * 5 + i) * plane + k], plain[(2 * i) * plane + k] + plain[(2 * i + 1) * plane + k], 1e-5);
      EXPECT_NEAR(msf[(2 * 5 + i) * plane + k],
                  plain[(3 * i) * plane + k] + plain[(3 * i + 1) * plane + k] + plain[(3 * i + 2) * plane + k], 1e-5);
    }
  }
  // The whole-sphere channel holds every vote.
  float whole = 0.f;
  for (int i = 0; i < 5 * plane; ++i) whole += msf[2 * 5 * plane + i];
  EXPECT_NEAR(whole, 2048.f, 1e-2);
}

TEST(Voxelizer, RotationAboutZByNineDegreeStepsRollsTheAzimuthAxis) {
  const VoxelConfig c;
  const SphericalVoxelizer vox(c);
  Points pts = random_ball(2000, 0.30f, 3);
  pts.push_back(Point(0.f, 0.f, 0.f));
  pts.push_back(Point(0.f, 0.f, -0.1f));
  const auto base = vox.voxelize(pts);
  for (int k : {1, 3, 7, 20, 39}) {
    const Eigen::Matrix3f Rz = Eigen::AngleAxisf(k * 2.f * kPi / c.n_phi, Eigen::Vector3f::UnitZ()).toRotationMatrix();
    Points rotated;
    for (const auto& p : pts) rotated.push_back(Rz * p);
    const auto g = vox.voxelize(rotated);
    float max_diff = 0.f;
    for (int r = 0; r < c.n_r; ++r)
      for (int t = 0; t < c.n_theta; ++t)
        for (int p = 0; p < c.n_phi; ++p)
          max_diff = std::max(max_diff, std::abs(g[at(c, r, t, (p + k) % c.n_phi)] - base[at(c, r, t, p)]));
    EXPECT_LT(max_diff, 2e-3f) << "k = " << k;
  }
  // A half-bin rotation is not a pure roll: the test above is not trivially satisfied.
  const Eigen::Matrix3f Rh = Eigen::AngleAxisf(kPi / c.n_phi, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  Points half;
  for (const auto& p : pts) half.push_back(Rh * p);
  const auto gh = vox.voxelize(half);
  float diff = 0.f;
  for (std::size_t i = 0; i < gh.size(); ++i) diff = std::max(diff, std::abs(gh[i] - base[i]));
  EXPECT_GT(diff, 0.1f);
}

TEST(Voxelizer, InterpolationWeightsAtCentresBetweenCentresAndBoundaries) {
  const VoxelConfig c;
  const SphericalVoxelizer vox(c);
  const float dr = c.radius / c.n_r, dt = kPi / c.n_theta, dp = 2.f * kPi / c.n_phi;
  // Exactly at a bin centre: one cell gets everything.
  {
    const auto g = vox.voxelize(Points{spherical(4.5f * dr, 7.5f * dt, 10.5f * dp)});
    EXPECT_NEAR(g[at(c, 4, 7, 10)], 1.f, 1e-4);
  }
  // A quarter step past a centre on every axis: weights 0.75 / 0.25 per axis, 8 cells.
  {
    const auto g = vox.voxelize(Points{spherical(4.75f * dr, 7.75f * dt, 10.75f * dp)});
    EXPECT_NEAR(g[at(c, 4, 7, 10)], 0.75f * 0.75f * 0.75f, 1e-3);
    EXPECT_NEAR(g[at(c, 5, 8, 11)], 0.25f * 0.25f * 0.25f, 1e-3);
    EXPECT_NEAR(g[at(c, 5, 7, 10)], 0.25f * 0.75f * 0.75f, 1e-3);
    EXPECT_NEAR(sum(g), 1.f, 1e-5);
  }
  // r below the first centre: full radial weight on bin 0 (paper's rule).
  {
    const auto g = vox.voxelize(Points{spherical(0.2f * dr, 7.5f * dt, 10.5f * dp)});
    EXPECT_NEAR(g[at(c, 0, 7, 10)], 1.f, 1e-4);
  }
  // r beyond the last centre: full weight on the last bin (our fix: no lost half vote).
  {
    const auto g = vox.voxelize(Points{spherical(14.9f * dr, 7.5f * dt, 10.5f * dp)});
    EXPECT_NEAR(g[at(c, 14, 7, 10)], 1.f, 1e-4);
  }
  // theta within half a step of either pole: full elevation weight on the edge bin.
  {
    const auto g = vox.voxelize(Points{spherical(4.5f * dr, 0.3f * dt, 10.5f * dp)});
    EXPECT_NEAR(g[at(c, 4, 0, 10)], 1.f, 1e-4);
    const auto h = vox.voxelize(Points{spherical(4.5f * dr, kPi - 0.3f * dt, 10.5f * dp)});
    EXPECT_NEAR(h[at(c, 4, c.n_theta - 1, 10)], 1.f, 1e-4);
  }
  // phi just above 0 wraps: split between the last and the first azimuth bin.
  {
    const auto g = vox.voxelize(Points{spherical(4.5f * dr, 7.5f * dt, 0.25f * dp)});
    EXPECT_NEAR(g[at(c, 4, 7, c.n_phi - 1)], 0.25f, 1e-3);
    EXPECT_NEAR(g[at(c, 4, 7, 0)], 0.75f, 1e-3);
  }
  // On the z axis (undefined azimuth): spread evenly over all azimuth bins.
  {
    const auto g = vox.voxelize(Points{Point(0.f, 0.f, 4.5f * dr)});
    for (int p = 0; p < c.n_phi; ++p) EXPECT_NEAR(g[at(c, 4, 0, p)], 1.f / c.n_phi, 1e-6);
  }
}

TEST(Voxelizer, InvalidConfigIsRejected) {
  VoxelConfig c;
  c.n_phi = 0;
  EXPECT_THROW(SphericalVoxelizer{c}, InputError);
  VoxelConfig m;
  m.msf = true;
  m.n_r = 16;
  EXPECT_THROW(SphericalVoxelizer{m}, InputError);
  VoxelConfig r;
  r.radius = -1.f;
  EXPECT_THROW(SphericalVoxelizer{r}, InputError);
}
