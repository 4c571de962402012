// SPDX-License-Identifier: BSD-3-Clause
// The AVX2 + FMA kernels (compiled with -mavx2 -mfma, see native_kernels.hpp for what this file must not
// include). Convolutions run the shared row kernel (native_row_kernel.hpp) on 8-lane vectors, NP output
// cells x COV vectors with NP * COV = 12 of the 16 ymm registers (the rest hold the weights of one input
// channel), or AVX-512's where the shape asks for it. A Winograd layer (conv_winograd_avx2) runs its
// products through the same blocks; taps that read theta padding are left out everywhere (their inputs
// are zeros).
#include "features/native_kernels.hpp"
#include "features/native_row_kernel.hpp"

#include <immintrin.h>

namespace spherenet::native {
namespace {

using Index = std::size_t;
constexpr Index kLanes = 8;  // floats per ymm register

TapRows theta_taps(const ConvShape& s, int to) {
  const int first = to * s.st;  // the padded input row of tap 0
  TapRows t;
  t.begin = first >= s.theta_lo ? 0 : (s.theta_lo - first + s.dt - 1) / s.dt;
  t.end = first >= s.theta_hi ? 0 : (s.theta_hi - 1 - first) / s.dt + 1;
  t.end = t.end < s.kt ? t.end : s.kt;
  t.begin = t.begin < t.end ? t.begin : t.end;
  return t;
}

// The 8-lane vector of the shared row kernel (native_row_kernel.hpp).
struct Avx2 {
  using reg = __m256;
  static constexpr Index lanes = kLanes;
  static reg load(const float* p) { return _mm256_loadu_ps(p); }
  static void store(float* p, reg v) { _mm256_storeu_ps(p, v); }
  static reg broadcast(const float* p) { return _mm256_broadcast_ss(p); }
  static reg fmadd(reg a, reg b, reg c) { return _mm256_fmadd_ps(a, b, c); }
  static reg relu(reg v) { return _mm256_max_ps(v, _mm256_setzero_ps()); }
};

// An 8 x 8 transpose: r[c] holding one output channel of 8 cells becomes r[k] holding the 8 channels of cell k.
inline void transpose8(__m256 r[8]) {
  const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
  const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
  const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
  const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
  const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xEE);
  const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xEE);
  const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xEE);
  const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xEE);
  r[0] = _mm256_permute2f128_ps(u0, u4, 0x20), r[1] = _mm256_permute2f128_ps(u1, u5, 0x20);
  r[2] = _mm256_permute2f128_ps(u2, u6, 0x20), r[3] = _mm256_permute2f128_ps(u3, u7, 0x20);
  r[4] = _mm256_permute2f128_ps(u0, u4, 0x31), r[5] = _mm256_permute2f128_ps(u1, u5, 0x31);
  r[6] = _mm256_permute2f128_ps(u2, u6, 0x31), r[7] = _mm256_permute2f128_ps(u3, u7, 0x31);
}

// Bit k set: tap row k (radial j = k / kt, theta a = k % kt; kr * kt <= 64) of the block of 8 cells at x0
// reads an input that is not +0. A patch's grid is mostly empty space: on real fragments 87% of its cells
// are zero, and 77% of its runs of 8 cells along phi. A row of zero inputs adds only exact zeros to every
// sum, so leaving it out keeps every sum as it was (but for the sign of a zero sum, which the ReLU's max
// with +0 erases).
unsigned long long live_rows(const ConvShape& s, const float* x0, TapRows taps) {
  const Index row = static_cast<Index>(s.phi_size), plane = static_cast<Index>(s.theta_size) * row;
  unsigned long long live = 0;
  for (int j = 0; j < s.kr; ++j)
    for (int a = taps.begin, k = j * s.kt + a; a < taps.end; ++a, ++k) {
      const float* x = x0 + static_cast<Index>(j) * plane + static_cast<Index>(a * s.dt) * row;
      __m256i any = _mm256_setzero_si256();
      for (int b = 0; b < s.kp; ++b)
        any = _mm256_or_si256(any, _mm256_castps_si256(_mm256_loadu_ps(x + static_cast<Index>(b * s.dp))));
      live |= static_cast<unsigned long long>(_mm256_testz_si256(any, any) == 0) << k;
    }
  return live;
}

// A single input channel (the first layer): the 8 inputs of 8 neighbouring cells under one tap are
// contiguous, so one load feeds 8 FMAs, one per output channel, each register holding a channel for 8
// cells; a transpose stores them channels-last. conv_block broadcasts each input instead, which for one
// input channel leaves more loop than arithmetic. Every output is the same chain of FMAs as there.
void conv_block_single_input(const ConvShape& s, const float* x0, const float* weights, int co0, const float* bias,
                             float* y, TapRows taps) {
  const Index cout = static_cast<Index>(s.cout);
  const __m256 zero = _mm256_setzero_ps();
  unsigned long long live = live_rows(s, x0, taps);
  if (live == 0) {  // every input zero (most blocks of a patch): each cell's outputs are the bias
    const __m256 b = _mm256_loadu_ps(bias + co0), v = s.relu ? _mm256_max_ps(b, zero) : b;
    for (int k = 0; k < 8; ++k) _mm256_storeu_ps(y + static_cast<Index>(k) * cout + static_cast<Index>(co0), v);
    return;
  }
  __m256 acc[8];
  for (int c = 0; c < 8; ++c) acc[c] = _mm256_set1_ps(bias[co0 + c]);
  const Index row = static_cast<Index>(s.phi_size), plane = static_cast<Index>(s.theta_size) * row;
  const Index row_weights = static_cast<Index>(s.kp) * cout;
  // The rows in order, as the direct loop has them: each sum is the same chain of FMAs less its zero terms.
  for (; live != 0; live &= live - 1) {
    const int k = __builtin_ctzll(live);
    const float* x = x0 + static_cast<Index>(k / s.kt) * plane + static_cast<Index>(k % s.kt * s.dt) * row;
    const float* w = weights + co0 + static_cast<Index>(k) * row_weights;
    for (int b = 0; b < s.kp; ++b) {
      const __m256 xv = _mm256_loadu_ps(x + static_cast<Index>(b * s.dp));
      const float* wb = w + static_cast<Index>(b) * cout;
#pragma GCC unroll 8
      for (int c = 0; c < 8; ++c) acc[c] = _mm256_fmadd_ps(xv, _mm256_broadcast_ss(wb + c), acc[c]);
    }
  }
  for (__m256& v : acc) v = s.relu ? _mm256_max_ps(v, zero) : v;
  transpose8(acc);
  for (int k = 0; k < 8; ++k) _mm256_storeu_ps(y + static_cast<Index>(k) * cout + static_cast<Index>(co0), acc[k]);
}

void conv_row_single_input(const ConvShape& s, const float* x_row, const float* weights, const float* bias,
                           float* y_row, TapRows taps) {
  const Index cout = static_cast<Index>(s.cout);
  for (int co0 = 0; co0 < s.cout; co0 += 8) {
    int po = 0;
    for (; po + 8 <= s.phi_out; po += 8)
      conv_block_single_input(s, x_row + po, weights, co0, bias, y_row + static_cast<Index>(po) * cout, taps);
    if (po < s.phi_out)
      conv_rest<Avx2, 8, 1>(s.phi_out - po, s, x_row + po, weights, co0, bias, y_row + static_cast<Index>(po) * cout,
                            taps);
  }
}

// One input channel (at most 64 tap rows, live_rows' mask): its own kernel. Else AVX-512's where s asks for
// it and one fits, else the widest channel block that divides cout (cout % 8 == 0), with as many cells as
// registers allow. `prefer` (may be null) goes before the AVX2 table.
RowKernel row_kernel(const ConvShape& s, RowKernel prefer = nullptr) {
  if (single_input_rows(s)) return conv_row_single_input;
  if (avx512_rows(s)) return row_kernel_avx512(s.cout, s.phi_out);
  if (prefer != nullptr) return prefer;
  const int vectors = s.cout / 8;
  if (vectors % 4 == 0) return conv_row<Avx2, 3, 4>;
  if (vectors % 3 == 0) return conv_row<Avx2, 4, 3>;
  if (vectors % 2 == 0) return conv_row<Avx2, 6, 2>;
  return conv_row<Avx2, 12, 1>;
}

// Calls f(tile, phi) for every Winograd tile of a row in order: phi is the padded input (and output) cell of
// its first output; its 4 outputs and 6 inputs are dp cells apart.
template <typename F>
void for_each_tile(const ConvShape& s, F f) {
  int tile = 0;
  for (int c = 0; c < s.dp; ++c) {
    const int n = (s.phi_out - c + s.dp - 1) / s.dp;
    for (int m = 0; m < n; m += 4) f(tile++, c + s.dp * (m + 4 <= n ? m : n - 4));
  }
}

// B^T d for channels [ci, ci + 8) of one tile: x its six input cells; v[f * stride].
inline void winograd_input8(const float* const x[6], Index ci, float* v, Index stride) {
  const __m256 d0 = _mm256_loadu_ps(x[0] + ci), d1 = _mm256_loadu_ps(x[1] + ci), d2 = _mm256_loadu_ps(x[2] + ci);
  const __m256 d3 = _mm256_loadu_ps(x[3] + ci), d4 = _mm256_loadu_ps(x[4] + ci), d5 = _mm256_loadu_ps(x[5] + ci);
  const __m256 two = _mm256_set1_ps(2.f), four = _mm256_set1_ps(4.f), five = _mm256_set1_ps(5.f);
  _mm256_storeu_ps(v, _mm256_fmadd_ps(four, d0, _mm256_fnmadd_ps(five, d2, d4)));
  _mm256_storeu_ps(v + stride, _mm256_fnmadd_ps(four, _mm256_add_ps(d1, d2), _mm256_add_ps(d3, d4)));
  _mm256_storeu_ps(v + 2 * stride, _mm256_fmadd_ps(four, _mm256_sub_ps(d1, d2), _mm256_sub_ps(d4, d3)));
  _mm256_storeu_ps(v + 3 * stride, _mm256_fmadd_ps(two, _mm256_sub_ps(d3, d1), _mm256_sub_ps(d4, d2)));
  _mm256_storeu_ps(v + 4 * stride, _mm256_fmadd_ps(two, _mm256_sub_ps(d1, d3), _mm256_sub_ps(d4, d2)));
  _mm256_storeu_ps(v + 5 * stride, _mm256_fmadd_ps(four, d1, _mm256_fnmadd_ps(five, d3, d5)));
}

// A^T m + bias (then ReLU) for 8 channels of one tile: m[f * stride], y its first output, `step` apart.
inline void winograd_output8(const float* m, Index stride, __m256 bias, bool relu, float* y, Index step) {
  const __m256 m0 = _mm256_loadu_ps(m), m1 = _mm256_loadu_ps(m + stride), m2 = _mm256_loadu_ps(m + 2 * stride);
  const __m256 m3 = _mm256_loadu_ps(m + 3 * stride), m4 = _mm256_loadu_ps(m + 4 * stride);
  const __m256 m5 = _mm256_loadu_ps(m + 5 * stride);
  const __m256 a = _mm256_add_ps(m1, m2), b = _mm256_sub_ps(m1, m2);
  const __m256 c = _mm256_add_ps(m3, m4), d = _mm256_sub_ps(m3, m4);
  __m256 y4[4] = {_mm256_add_ps(_mm256_add_ps(m0, a), c), _mm256_fmadd_ps(_mm256_set1_ps(2.f), d, b),
                  _mm256_fmadd_ps(_mm256_set1_ps(4.f), c, a),
                  _mm256_add_ps(_mm256_fmadd_ps(_mm256_set1_ps(8.f), d, b), m5)};
  for (int i = 0; i < 4; ++i) {
    const __m256 v = _mm256_add_ps(y4[i], bias);
    _mm256_storeu_ps(y + static_cast<Index>(i) * step, relu ? _mm256_max_ps(v, _mm256_setzero_ps()) : v);
  }
}

// The transformed tiles of every padded row a tap reads, [row][6][tile][cin], from the unpadded input (see
// conv_winograd_avx2): padded phi cell p is input cell p - phi_lo, wrapped around once.
void winograd_inputs(const ConvShape& s, const float* in, int rows, Index tiles, float* v) {
  const Index cin = static_cast<Index>(s.cin), stride = tiles * cin;
  const Index in_row = static_cast<Index>(s.phi_in) * cin;
  const int theta_in = s.theta_hi - s.theta_lo;
  for (int r = 0; r < rows; ++r, v += 6 * stride) {
    const int radial = r / s.theta_size, theta = r % s.theta_size - s.theta_lo;
    if (theta < 0 || theta >= theta_in) continue;  // theta padding: no tap reads it
    const float* x_row =
        in + (static_cast<Index>(radial) * static_cast<Index>(theta_in) + static_cast<Index>(theta)) * in_row;
    for_each_tile(s, [&](int tile, int phi) {
      const float* x[6];
      for (int k = 0; k < 6; ++k) {
        const int p = phi + k * s.dp - s.phi_lo;
        x[k] = x_row + static_cast<Index>(p < 0 ? p + s.phi_in : (p >= s.phi_in ? p - s.phi_in : p)) * cin;
      }
      for (Index ci = 0; ci < cin; ci += kLanes)
        winograd_input8(x, ci, v + static_cast<Index>(tile) * cin + ci, stride);
    });
  }
}

// log(u) for u >= 1 (finite): u = m 2^e with m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(t), t = (m-1)/(m+1),
// |t| <= 0.172, by its series to t^9 (relative error ~1e-9, below float rounding).
__m256 log_ps(__m256 u) {
  const __m256 one = _mm256_set1_ps(1.f);
  const __m256i bits = _mm256_castps_si256(u);
  const __m256i e = _mm256_sub_epi32(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(127));
  __m256 m = _mm256_castsi256_ps(
      _mm256_or_si256(_mm256_and_si256(bits, _mm256_set1_epi32(0x007fffff)), _mm256_set1_epi32(0x3f800000)));
  const __m256 upper = _mm256_cmp_ps(m, _mm256_set1_ps(1.41421356f), _CMP_GT_OQ);
  m = _mm256_blendv_ps(m, _mm256_mul_ps(m, _mm256_set1_ps(0.5f)), upper);
  const __m256 exponent = _mm256_add_ps(_mm256_cvtepi32_ps(e), _mm256_and_ps(upper, one));
  const __m256 t = _mm256_div_ps(_mm256_sub_ps(m, one), _mm256_add_ps(m, one));
  const __m256 t2 = _mm256_mul_ps(t, t);
  __m256 series = _mm256_set1_ps(2.f / 9.f);
  series = _mm256_fmadd_ps(series, t2, _mm256_set1_ps(2.f / 7.f));
  series = _mm256_fmadd_ps(series, t2, _mm256_set1_ps(2.f / 5.f));
  series = _mm256_fmadd_ps(series, t2, _mm256_set1_ps(2.f / 3.f));
  series = _mm256_fmadd_ps(series, t2, _mm256_set1_ps(2.f));
  const __m256 ln2_hi = _mm256_set1_ps(0.693145752f), ln2_lo = _mm256_set1_ps(1.42860677e-06f);
  return _mm256_fmadd_ps(exponent, ln2_hi, _mm256_fmadd_ps(exponent, ln2_lo, _mm256_mul_ps(t, series)));
}

// log1p(y) = log(u) * y / (u - 1) with u = 1 + y rounded: the quotient cancels u's rounding error; y
// itself where u == 1.
__m256 log1p_ps(__m256 y) {
  const __m256 u = _mm256_add_ps(_mm256_set1_ps(1.f), y);
  const __m256 d = _mm256_sub_ps(u, _mm256_set1_ps(1.f));
  const __m256 r = _mm256_mul_ps(log_ps(u), _mm256_div_ps(y, d));
  return _mm256_blendv_ps(r, y, _mm256_cmp_ps(d, _mm256_setzero_ps(), _CMP_EQ_OQ));
}

}  // namespace

void conv_avx2(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out) {
  const RowKernel kernel = row_kernel(s);
  const Index cin = static_cast<Index>(s.cin), cout = static_cast<Index>(s.cout);
  for (int ro = 0; ro < s.r_out; ++ro)
    for (int to = 0; to < s.theta_out; ++to) {
      const Index in_cell =
          static_cast<Index>(ro * s.sr) * static_cast<Index>(s.theta_size) + static_cast<Index>(to * s.st);
      const Index out_cell = static_cast<Index>(ro) * static_cast<Index>(s.theta_out) + static_cast<Index>(to);
      kernel(s, in + in_cell * static_cast<Index>(s.phi_size) * cin, weights, bias,
             out + out_cell * static_cast<Index>(s.phi_out) * cout, theta_taps(s, to));
    }
}

// The transformed inputs, then per output row six products (one per transform point, each a 1-tap-wide
// convolution of conv_avx2's row kernel over the tiles), then their output transform.
void conv_winograd_avx2(const ConvShape& s, const float* in, const float* u, const float* bias, float* out,
                        float* scratch) {
  const Index tiles = static_cast<Index>(winograd_tiles(s));
  const Index cin = static_cast<Index>(s.cin), cout = static_cast<Index>(s.cout);
  const int rows = ((s.r_out - 1) * s.sr + s.kr) * s.theta_size;
  float* v = scratch;
  float* m = v + static_cast<Index>(rows) * 6 * tiles * cin;
  float* zero = m + 6 * tiles * cout;
  for (Index c = 0; c < cout; ++c) zero[c] = 0.f;
  winograd_inputs(s, in, rows, tiles, v);
  ConvShape g = s;
  g.kp = 1, g.dp = 1, g.phi_size = static_cast<int>(6 * tiles), g.phi_out = static_cast<int>(tiles), g.relu = false;
  // Rows of 5 or 10 tiles (40 phi cells at dilation 1 or 2) fill AVX2 blocks of 5 cells exactly.
  const RowKernel kernel = row_kernel(g, tiles % 5 == 0 && s.cout % 16 == 0 ? conv_row<Avx2, 5, 2> : nullptr);
  const Index u_size = static_cast<Index>(s.kr) * static_cast<Index>(s.kt) * cin * cout;
  const Index step = static_cast<Index>(s.dp) * cout;
  for (int ro = 0; ro < s.r_out; ++ro)
    for (int to = 0; to < s.theta_out; ++to) {
      const Index in_row =
          static_cast<Index>(ro * s.sr) * static_cast<Index>(s.theta_size) + static_cast<Index>(to * s.st);
      const float* x = v + in_row * 6 * tiles * cin;
      const TapRows taps = theta_taps(s, to);
      for (Index f = 0; f < 6; ++f) kernel(g, x + f * tiles * cin, u + f * u_size, zero, m + f * tiles * cout, taps);
      float* y = out + (static_cast<Index>(ro) * static_cast<Index>(s.theta_out) + static_cast<Index>(to)) *
                           static_cast<Index>(s.phi_out) * cout;
      for_each_tile(s, [&](int tile, int phi) {
        for (Index co = 0; co < cout; co += kLanes)
          winograd_output8(m + static_cast<Index>(tile) * cout + co, tiles * cout, _mm256_loadu_ps(bias + co), s.relu,
                           y + static_cast<Index>(phi) * cout + co, step);
      });
    }
}

void log1p_scaled_avx2(const float* in, float* out, std::size_t n, float scale) {
  const __m256 sv = _mm256_set1_ps(scale);
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {  // most cells of a grid are empty: log1p(+0) is +0
    const __m256 x = _mm256_loadu_ps(in + i);
    const __m256i bits = _mm256_castps_si256(x);
    _mm256_storeu_ps(out + i, _mm256_testz_si256(bits, bits) ? x : log1p_ps(_mm256_mul_ps(x, sv)));
  }
  if (i < n) {
    float tail[8] = {0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f};
    for (std::size_t k = 0; i + k < n; ++k) tail[k] = in[i + k];
    const __m256 r = log1p_ps(_mm256_mul_ps(_mm256_loadu_ps(tail), sv));
    _mm256_storeu_ps(tail, r);
    for (std::size_t k = 0; i + k < n; ++k) out[i + k] = tail[k];
  }
}

}  // namespace spherenet::native
