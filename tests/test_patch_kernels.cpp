// SPDX-License-Identifier: BSD-3-Clause
// The patch front end's AVX2 loops against the portable ones, bit for bit: the cell index's cells, the ball
// query's distance test, the nearest point, the LRF's sums, the polynomial angles and the votes, on random input and on
// the edge cases each loop has a rule for (points beyond the radius, on the z axis, at the azimuth's wrap, at the
// poles, one-bin axes, counts that are not multiples of the vector width).
#include "features/patch_kernels.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace spherenet::patch_kernels {
namespace {

#define SKIP_WITHOUT_AVX2()                                                   \
  if (!has_avx2()) {                                                          \
    GTEST_SKIP() << "this CPU has no AVX2: only the portable loops run here"; \
  }

std::vector<float> uniform(std::size_t n, float lo, float hi, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

template <class T>
bool same_bits(const T* a, const T* b, std::size_t n) {
  return std::memcmp(a, b, n * sizeof(T)) == 0;
}

TEST(PatchKernels, CellKeysAreTheSame) {
  SKIP_WITHOUT_AVX2();
  std::mt19937 rng(6);
  std::vector<float> xyz = uniform(std::size_t{3} * 1003, -50.f, 50.f, rng);
  xyz[4] = -0.f, xyz[7] = 1e9f, xyz[11] = std::numeric_limits<float>::quiet_NaN(), xyz[20] = -2.5f;  // edge values
  for (const std::size_t n : {std::size_t{1003}, std::size_t{8}, std::size_t{5}}) {
    std::vector<int> a(3 * n, 7), b(3 * n, 9);
    const std::size_t out_a = portable().cell_keys(xyz.data(), n, 1.f / 0.3f, 1e6f, a.data());
    const std::size_t out_b = avx2().cell_keys(xyz.data(), n, 1.f / 0.3f, 1e6f, b.data());
    EXPECT_EQ(out_a, 2u);  // the 1e9 and the NaN point
    EXPECT_EQ(out_a, out_b);
    EXPECT_EQ(a, b) << n;
  }
}

TEST(PatchKernels, BallRunsAreTheSame) {
  SKIP_WITHOUT_AVX2();
  std::mt19937 rng(1);
  const std::size_t n = 5000;
  const auto x = uniform(n, -1.f, 1.f, rng), y = uniform(n, -1.f, 1.f, rng), z = uniform(n, -1.f, 1.f, rng);
  for (int trial = 0; trial < 200; ++trial) {
    const int first = static_cast<int>(rng() % 1000), count = static_cast<int>(rng() % 3000);
    const float q[3] = {x[rng() % n], y[rng() % n], z[rng() % n]};
    const float r2 = trial % 3 == 0 ? 0.f : uniform(1, 0.f, 2.f, rng)[0];
    std::vector<int> ids_a(static_cast<std::size_t>(count)), ids_b(ids_a.size());
    std::vector<float> d2_a(ids_a.size()), d2_b(ids_a.size());
    const std::size_t ka =
        portable().ball_run(x.data(), y.data(), z.data(), first, count, q, r2, ids_a.data(), d2_a.data());
    const std::size_t kb =
        avx2().ball_run(x.data(), y.data(), z.data(), first, count, q, r2, ids_b.data(), d2_b.data());
    ASSERT_EQ(ka, kb);
    ASSERT_TRUE(same_bits(ids_a.data(), ids_b.data(), ka));
    ASSERT_TRUE(same_bits(d2_a.data(), d2_b.data(), ka));
  }
}

TEST(PatchKernels, NearestIsTheSameWithTies) {
  SKIP_WITHOUT_AVX2();
  std::mt19937 rng(2);
  EXPECT_EQ(portable().nearest(nullptr, nullptr, 0), -1);
  EXPECT_EQ(avx2().nearest(nullptr, nullptr, 0), -1);
  for (int trial = 0; trial < 300; ++trial) {
    const std::size_t n = 1 + rng() % 100;
    std::vector<int> ids(n);
    std::vector<float> d2(n);
    for (std::size_t i = 0; i < n; ++i) {
      ids[i] = static_cast<int>(rng() % 50);          // repeated and unordered indices
      d2[i] = static_cast<float>(rng() % 4) * 0.25f;  // many equal distances
    }
    ASSERT_EQ(portable().nearest(ids.data(), d2.data(), n), avx2().nearest(ids.data(), d2.data(), n)) << n;
  }
}

TEST(PatchKernels, LrfSumsAreTheSame) {
  SKIP_WITHOUT_AVX2();
  std::mt19937 rng(3);
  const std::size_t points = 20000;
  const auto xyz = uniform(3 * points, -0.4f, 0.4f, rng);  // many beyond the 0.3 radius: the filter runs
  for (const std::size_t n : {0, 1, 3, 7, 8, 9, 63, 64, 65, 100, 129, 10000}) {
    // Runs of consecutive points (what a ball query returns) broken by scattered ones, up to the last point.
    std::vector<int> support(n);
    int next = static_cast<int>(rng() % points);
    for (int& s : support) {
      if (rng() % 16 == 0 || next >= static_cast<int>(points)) next = static_cast<int>(rng() % points);
      s = next++;
    }
    if (n > 0) support.back() = static_cast<int>(points) - 1;
    const float keypoint[3] = {0.01f, -0.02f, 0.03f};
    LrfSums a, b;
    portable().lrf_sums(xyz.data(), support.data(), n, keypoint, 0.3f, a);
    avx2().lrf_sums(xyz.data(), support.data(), n, keypoint, 0.3f, b);
    EXPECT_TRUE(same_bits(a.sum, b.sum, 10)) << n;
    EXPECT_EQ(a.used, b.used) << n;
    if (n == 10000) {
      EXPECT_LT(a.used, 10000);  // some neighbours were beyond the radius
    }
  }
}

// Random points plus the special ones: the origin, on the z axis both ways, on each half axis, the
// negative x axis (azimuth pi), just below the positive x axis (azimuth just under 2 pi).
std::vector<float> angle_points(std::mt19937& rng) {
  std::vector<float> xyz = uniform(std::size_t{3} * 300, -0.35f, 0.35f, rng);
  const float special[][3] = {{0, 0, 0},     {0, 0, 0.1f}, {0, 0, -0.1f}, {1e-9f, 0, 0.2f},  {0.1f, 0, 0},
                              {-0.1f, 0, 0}, {0, 0.1f, 0}, {0, -0.1f, 0}, {0.1f, -1e-8f, 0}, {0.1f, 0.1f, 0.1f}};
  for (const auto& p : special) xyz.insert(xyz.end(), p, p + 3);
  return xyz;
}

TEST(PatchKernels, PolynomialAnglesAreTheSame) {
  SKIP_WITHOUT_AVX2();
  std::mt19937 rng(4);
  const std::vector<float> xyz = angle_points(rng);
  const std::size_t total = xyz.size() / 3;
  for (std::size_t first = 0; first < total; first += 61) {
    const std::size_t n = std::min<std::size_t>(total - first, 1 + first % 64);
    float ra[64], ta[64], pa[64], rb[64], tb[64], pb[64];
    unsigned char axa[64], axb[64];
    portable().polynomial_angles(xyz.data() + 3 * first, n, ra, ta, pa, axa);
    avx2().polynomial_angles(xyz.data() + 3 * first, n, rb, tb, pb, axb);
    ASSERT_TRUE(same_bits(ra, rb, n) && same_bits(ta, tb, n) && same_bits(pa, pb, n) && same_bits(axa, axb, n));
  }
  // The last block holds the special points: the z axis ones are flagged.
  float r[10], t[10], p[10];
  unsigned char axis[10];
  avx2().polynomial_angles(xyz.data() + 3 * (total - 10), 10, r, t, p, axis);
  EXPECT_EQ(axis[1] + axis[2] + axis[3], 3);
  EXPECT_EQ(axis[4] + axis[5] + axis[6] + axis[7], 0);
}

TEST(PatchKernels, VotesAreTheSame) {
  SKIP_WITHOUT_AVX2();
  std::mt19937 rng(5);
  const std::vector<float> xyz = angle_points(rng);
  const std::size_t n = xyz.size() / 3;
  std::vector<float> r(n), theta(n), phi(n);
  std::vector<unsigned char> axis(n);
  for (std::size_t first = 0; first < n; first += 64)
    portable().polynomial_angles(xyz.data() + 3 * first, std::min<std::size_t>(64, n - first), r.data() + first,
                                 theta.data() + first, phi.data() + first, axis.data() + first);
  phi[0] = 6.28318530717958647692f;  // the azimuth's upper end: the last bin wraps to the first
  theta[1] = 3.14159265358979323846f;
  for (const VoteGrid g : {VoteGrid{0.3f, 15, 20, 40}, VoteGrid{0.3f, 1, 1, 1}, VoteGrid{0.25f, 4, 3, 7}}) {
    const std::size_t cells = static_cast<std::size_t>(g.n_r) * g.n_theta * g.n_phi;
    for (const std::size_t count : {n, std::size_t{13}, std::size_t{8}, std::size_t{1}}) {
      std::vector<float> a(cells, 0.f), b(cells, 0.f);
      portable().vote(r.data(), theta.data(), phi.data(), axis.data(), count, g, a.data());
      avx2().vote(r.data(), theta.data(), phi.data(), axis.data(), count, g, b.data());
      ASSERT_TRUE(same_bits(a.data(), b.data(), cells))
          << g.n_r << " x " << g.n_theta << " x " << g.n_phi << ", " << count;
    }
  }
}

}  // namespace
}  // namespace spherenet::patch_kernels
