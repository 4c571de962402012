// SPDX-License-Identifier: BSD-3-Clause
// The native network's kernels: the AVX2 + FMA build against the portable one on every block shape it
// picks (8, 16, 24, 32, 40 and 48 output channels, and the one for a single input channel), and the AVX-512
// row kernels against the AVX2 ones bit for bit where the CPU has AVX-512F, with strides,
// dilations and kernels of the bundled nets, on rows that end in a partial block and rows that do not;
// the vectorised log1p against libm.
#include "features/native_kernels.hpp"
#include "util/cpu_features.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace spherenet::native {
namespace {

struct Case {
  int cin, cout, kr, kt, kp, sr, st, dt, dp;
};

// Input extents r x theta x phi before padding; theta padded by (kt - 1) * dt, phi by (kp - 1) * dp, each
// with half of it (rounded down) before the input.
ConvShape shape_of(const Case& c, int r, int t, int p, bool relu) {
  ConvShape s;
  s.cin = c.cin, s.cout = c.cout, s.kr = c.kr, s.kt = c.kt, s.kp = c.kp, s.sr = c.sr, s.st = c.st, s.dt = c.dt,
  s.dp = c.dp;
  s.theta_size = t + (c.kt - 1) * c.dt;
  s.theta_lo = (c.kt - 1) * c.dt / 2, s.theta_hi = s.theta_lo + t;
  s.phi_size = p + (c.kp - 1) * c.dp;
  s.phi_lo = (c.kp - 1) * c.dp / 2, s.phi_in = p;
  s.r_out = (r - c.kr) / c.sr + 1;
  s.theta_out = (s.theta_size - (c.kt - 1) * c.dt - 1) / c.st + 1;
  s.phi_out = p;
  s.relu = relu;
  return s;
}

std::vector<float> random_values(std::size_t n, std::mt19937& rng) {
  std::normal_distribution<float> g(0.f, 1.f);
  std::vector<float> v(n);
  for (float& x : v) x = g(rng);
  return v;
}

// One layer's random input (unpadded: core, and padded as the network pads it: in), weights and bias, and
// the portable kernel's output for them.
struct LayerData {
  ConvShape s;
  std::vector<float> core, in, w, b, ref;
};

// core [r][theta_in][phi_in][cin] -> [r][theta_size][phi_size][cin]: zero theta rows, phi wrapped around.
std::vector<float> padded(const ConvShape& s, int r, const std::vector<float>& core) {
  const int theta_in = s.theta_hi - s.theta_lo;
  std::vector<float> out(static_cast<std::size_t>(r) * s.theta_size * s.phi_size * s.cin, 0.f);
  for (int ri = 0; ri < r; ++ri)
    for (int t = 0; t < theta_in; ++t)
      for (int p = 0; p < s.phi_size; ++p) {
        const int q = ((p - s.phi_lo) % s.phi_in + s.phi_in) % s.phi_in;
        for (int c = 0; c < s.cin; ++c)
          out[((static_cast<std::size_t>(ri) * s.theta_size + s.theta_lo + t) * s.phi_size + p) * s.cin + c] =
              core[((static_cast<std::size_t>(ri) * theta_in + t) * s.phi_in + q) * s.cin + c];
      }
  return out;
}

// sparse: most runs of cells zero, as in a patch's grid (the single-input kernel skips tap rows of zeros).
// theta 5 (the nets' last layers): with dilations 4 and 8 some output rows have no tap inside the input.
LayerData layer_data(const Case& c, int phi, bool relu, std::mt19937& rng, bool sparse = false, int theta = 10) {
  LayerData d;
  const int r = c.kr == 1 ? 1 : 7;
  d.s = shape_of(c, r, theta, phi, relu);
  d.core = random_values(static_cast<std::size_t>(r) * theta * phi * c.cin, rng);
  if (sparse)
    for (std::size_t at = 0; at < d.core.size(); at += 5) {
      const std::size_t end = std::min(d.core.size(), at + 5);
      if (rng() % 4 != 0)
        std::fill(d.core.begin() + static_cast<std::ptrdiff_t>(at), d.core.begin() + static_cast<std::ptrdiff_t>(end),
                  0.f);
    }
  d.in = padded(d.s, r, d.core);
  d.w = random_values(static_cast<std::size_t>(c.kr) * c.kt * c.kp * c.cin * c.cout, rng);
  d.b = random_values(static_cast<std::size_t>(c.cout), rng);
  d.ref.resize(static_cast<std::size_t>(d.s.r_out) * d.s.theta_out * d.s.phi_out * c.cout);
  conv_portable(d.s, d.in.data(), d.w.data(), d.b.data(), d.ref.data());
  return d;
}

void expect_near_reference(const LayerData& d, const std::vector<float>& got, float tol, const char* what) {
  ASSERT_EQ(got.size(), d.ref.size());
  for (std::size_t i = 0; i < got.size(); ++i)
    ASSERT_NEAR(got[i], d.ref[i], tol * (1.f + std::fabs(d.ref[i])))
        << what << ", cin " << d.s.cin << " cout " << d.s.cout << " dilation " << d.s.dp << " phi " << d.s.phi_out
        << " at " << i;
}

// The same layer through conv_avx2 and conv_winograd_avx2 (where it fits), on the AVX2 or the AVX-512 row
// kernels; an empty Winograd output where it does not fit.
std::vector<float> direct_output(LayerData d, bool avx512) {
  d.s.avx512 = avx512;
  std::vector<float> got(d.ref.size(), -7.f);
  conv_avx2(d.s, d.in.data(), d.w.data(), d.b.data(), got.data());
  return got;
}

std::vector<float> winograd_output(LayerData d, bool avx512) {
  d.s.avx512 = avx512;
  if (!winograd_fits(d.s)) return {};
  std::vector<float> u(winograd_weight_size(d.s)), scratch(winograd_scratch_size(d.s), 3.f);
  winograd_weights(d.s, d.w.data(), u.data());
  std::vector<float> got(d.ref.size(), -7.f);
  conv_winograd_avx2(d.s, d.core.data(), u.data(), d.b.data(), got.data(), scratch.data());
  return got;
}

// Where the CPU has AVX-512F, both tests below also run every layer on the 16-lane row kernels: each output is
// the same chain of FMAs at either width, so the bits must agree, not only the values (16, 32 and 48 output
// channels take the AVX-512 blocks of 1 and 2 vectors, 24 and 40 none: AVX2's; rows of 40, 37 and 16 cells
// give blocks of 10 and 12, partial blocks and rows shorter than a block).
void expect_avx512_bits(const LayerData& d, const std::vector<float>& avx2, bool winograd) {
  if (!has_avx512f()) return;
  ASSERT_EQ(winograd ? winograd_output(d, true) : direct_output(d, true), avx2)
      << (winograd ? "winograd" : "direct") << " on AVX-512, cin " << d.s.cin << " cout " << d.s.cout << " phi "
      << d.s.phi_out;
}

TEST(NativeKernels, Avx2ConvolutionEqualsThePortableOne) {
  if (!has_avx2_fma()) GTEST_SKIP() << "this CPU has no AVX2 + FMA: only the portable kernels run here";
  std::mt19937 rng(5);
  const Case cases[] = {{1, 8, 3, 3, 3, 2, 2, 1, 1},   {8, 16, 3, 3, 3, 2, 2, 1, 1},  {16, 32, 3, 3, 3, 1, 1, 1, 1},
                        {32, 32, 1, 3, 3, 1, 1, 2, 2}, {32, 32, 1, 3, 3, 1, 1, 4, 4}, {32, 32, 1, 2, 2, 1, 1, 8, 8},
                        {5, 24, 1, 3, 3, 1, 1, 1, 1},  {3, 40, 2, 2, 3, 1, 2, 1, 2},  {1, 16, 2, 3, 2, 1, 1, 1, 2},
                        {8, 48, 2, 2, 3, 1, 2, 1, 2}};
  for (const Case& c : cases)
    for (const int phi : {40, 37, 16})  // 37: rows that end in a partial block
      for (const bool relu : {false, true})
        for (const bool sparse : {false, true}) {
          const LayerData d = layer_data(c, phi, relu, rng, sparse, sparse ? 5 : 10);
          const std::vector<float> got = direct_output(d, false);
          expect_avx512_bits(d, got, false);
          expect_near_reference(d, got, 1e-5f * std::sqrt(static_cast<float>(c.kr * c.kt * c.kp * c.cin)),
                                sparse ? "direct, sparse input" : "direct");
        }
}

// The bundled nets' 3-tap layers and others: dilations whose classes are not a multiple of 4 long (tiles
// that overlap), a class of exactly one tile (phi 16 at dilation 4), classes of different lengths (37).
TEST(NativeKernels, WinogradConvolutionEqualsThePortableOne) {
  if (!has_avx2_fma()) GTEST_SKIP() << "this CPU has no AVX2 + FMA: only the portable kernels run here";
  std::mt19937 rng(7);
  const Case cases[] = {{8, 16, 3, 3, 3, 2, 2, 1, 1},  {16, 32, 3, 3, 3, 1, 1, 1, 1}, {32, 32, 1, 3, 3, 1, 1, 2, 2},
                        {32, 32, 1, 3, 3, 1, 1, 4, 4}, {8, 24, 1, 3, 3, 1, 2, 2, 3},  {16, 40, 2, 1, 3, 1, 1, 1, 1}};
  for (const Case& c : cases)
    for (const int phi : {40, 37, 16})
      for (const bool relu : {false, true}) {
        const LayerData d = layer_data(c, phi, relu, rng, false, relu ? 10 : 5);
        ASSERT_TRUE(winograd_fits(d.s));
        const std::vector<float> got = winograd_output(d, false);
        expect_avx512_bits(d, got, true);
        expect_near_reference(d, got, 2e-5f * std::sqrt(static_cast<float>(c.kr * c.kt * c.kp * c.cin)), "winograd");
      }
}

TEST(NativeKernels, WinogradTakesOnlyThreeTapLayersWithFourOutputsPerClass) {
  std::mt19937 rng(9);
  EXPECT_TRUE(winograd_fits(layer_data({8, 16, 3, 3, 3, 2, 2, 1, 1}, 40, true, rng).s));
  EXPECT_FALSE(winograd_fits(layer_data({1, 8, 3, 3, 3, 2, 2, 1, 1}, 40, true, rng).s));      // one input channel
  EXPECT_FALSE(winograd_fits(layer_data({32, 32, 1, 2, 2, 1, 1, 8, 8}, 40, true, rng).s));    // 2 taps
  EXPECT_FALSE(winograd_fits(layer_data({32, 32, 1, 3, 3, 1, 1, 4, 4}, 15, true, rng).s));    // 3 or 4 per class
  EXPECT_EQ(winograd_tiles(layer_data({32, 32, 1, 3, 3, 1, 1, 4, 4}, 40, true, rng).s), 12);  // 4 classes of 10
  ConvShape unset = layer_data({8, 16, 3, 3, 3, 2, 2, 1, 1}, 40, true, rng).s;
  unset.phi_in = 0;  // where the input's own phi cells are unknown it cannot read the input unpadded
  EXPECT_FALSE(winograd_fits(unset));
  ConvShape wide_pad = layer_data({16, 32, 1, 3, 3, 1, 1, 1, 1}, 6, true, rng).s;  // padding 1 + 1 around 6 cells
  EXPECT_TRUE(winograd_fits(wide_pad));
  wide_pad.phi_lo = 7, wide_pad.phi_size = 7 + 6 + 1;  // more padding before than the input has cells
  EXPECT_FALSE(winograd_fits(wide_pad));
}

TEST(NativeKernels, VectorisedLog1pMatchesLibm) {
  std::vector<float> x = {0.f, 1e-30f, 1e-8f, 1e-4f, 0.01f, 0.4142f, 0.5f, 1.f, 2.f, 3.5f, 100.f, 1e4f, 1e8f, 3e38f};
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.f, 20.f);
  for (int i = 0; i < 1000; ++i) x.push_back(u(rng));
  for (const float scale : {1.f, 5.859375f}) {
    std::vector<float> a(x.size()), b(x.size());
    log1p_scaled_portable(x.data(), a.data(), x.size(), scale);
    (has_avx2_fma() ? log1p_scaled_avx2 : log1p_scaled_portable)(x.data(), b.data(), x.size(), scale);
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (std::isinf(x[i] * scale)) continue;
      EXPECT_NEAR(b[i], a[i], 4e-7f * std::fabs(a[i]) + 1e-38f) << "log1p(" << x[i] << " * " << scale << ")";
    }
    EXPECT_EQ(b[0], 0.f);  // empty cells stay exactly zero
  }
}

TEST(NativeKernels, TheInstructionSetCapNamesOne) {
  EXPECT_EQ(parse_isa_cap("portable"), CpuIsa::Portable);
  EXPECT_EQ(parse_isa_cap("avx2"), CpuIsa::Avx2);
  EXPECT_EQ(parse_isa_cap("avx512"), CpuIsa::Avx512);
  EXPECT_EQ(parse_isa_cap(nullptr), CpuIsa::Avx512);  // unset: no cap
  EXPECT_EQ(parse_isa_cap("AVX2"), CpuIsa::Avx512);   // unknown (names are lower case): no cap, and a warning
  EXPECT_EQ(has_avx512f(), kernel_isa() == CpuIsa::Avx512);
  EXPECT_EQ(has_avx2_fma(), kernel_isa() != CpuIsa::Portable);
}

// The one rule for which layers the AVX-512 row kernels run (the row kernel's choice and the engine's name).
TEST(NativeKernels, Avx512RowsTakeLayersOfSixteenKChannelsOnly) {
  std::mt19937 rng(13);
  ConvShape s = layer_data({16, 32, 3, 3, 3, 1, 1, 1, 1}, 40, true, rng).s;
  EXPECT_FALSE(avx512_rows(s));  // not asked for
  s.avx512 = true;
  EXPECT_TRUE(avx512_rows(s));
  s.cout = 24;
  EXPECT_FALSE(avx512_rows(s));  // no 16-lane block fits
  ConvShape first = layer_data({1, 16, 3, 3, 3, 2, 2, 1, 1}, 40, true, rng).s;
  first.avx512 = true;
  EXPECT_TRUE(single_input_rows(first));
  EXPECT_FALSE(avx512_rows(first));  // one input channel: its own kernel
}

}  // namespace
}  // namespace spherenet::native
