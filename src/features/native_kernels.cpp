// SPDX-License-Identifier: BSD-3-Clause
// The portable kernels: the reference the AVX2 ones are tested against, and the path of CPUs without AVX2.
#include "features/native_kernels.hpp"
#include "util/cpu_features.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace spherenet::native {

void conv_portable(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out) {
  std::vector<float> acc(static_cast<std::size_t>(s.cout));
  const std::size_t tap_size = static_cast<std::size_t>(s.cin) * static_cast<std::size_t>(s.cout);
  for (int ro = 0; ro < s.r_out; ++ro)
    for (int to = 0; to < s.theta_out; ++to)
      for (int po = 0; po < s.phi_out; ++po) {
        std::copy(bias, bias + s.cout, acc.begin());
        const float* w = weights;
        for (int j = 0; j < s.kr; ++j)
          for (int a = 0; a < s.kt; ++a)
            for (int b = 0; b < s.kp; ++b, w += tap_size) {
              const std::size_t cell =
                  (static_cast<std::size_t>(ro * s.sr + j) * static_cast<std::size_t>(s.theta_size) +
                   static_cast<std::size_t>(to * s.st + a * s.dt)) *
                      static_cast<std::size_t>(s.phi_size) +
                  static_cast<std::size_t>(po + b * s.dp);
              const float* x = in + cell * static_cast<std::size_t>(s.cin);
              for (int ci = 0; ci < s.cin; ++ci) {
                const float* wc = w + static_cast<std::size_t>(ci) * static_cast<std::size_t>(s.cout);
                for (int co = 0; co < s.cout; ++co) acc[static_cast<std::size_t>(co)] += x[ci] * wc[co];
              }
            }
        float* y =
            out +
            ((static_cast<std::size_t>(ro) * static_cast<std::size_t>(s.theta_out) + static_cast<std::size_t>(to)) *
                 static_cast<std::size_t>(s.phi_out) +
             static_cast<std::size_t>(po)) *
                static_cast<std::size_t>(s.cout);
        for (int co = 0; co < s.cout; ++co)
          y[co] = s.relu ? std::max(acc[static_cast<std::size_t>(co)], 0.f) : acc[static_cast<std::size_t>(co)];
      }
}

bool winograd_fits(const ConvShape& s) {
  // The transform reads the unpadded input and wraps phi once: the padding on each side is at most phi_in.
  const int phi_pad_hi = s.phi_size - s.phi_lo - s.phi_in;
  const bool wraps_once =
      s.phi_in > 0 && s.phi_lo >= 0 && s.phi_lo <= s.phi_in && phi_pad_hi >= 0 && phi_pad_hi <= s.phi_in;
  return s.kp == 3 && s.cin % 8 == 0 && s.cout % 8 == 0 && s.phi_out >= 4 * s.dp && wraps_once;
}

bool single_input_rows(const ConvShape& s) { return s.cin == 1 && s.kr * s.kt <= 64; }

bool avx512_rows(const ConvShape& s) { return s.avx512 && !single_input_rows(s) && s.cout % 16 == 0; }

int winograd_tiles(const ConvShape& s) {
  int tiles = 0;
  for (int c = 0; c < s.dp; ++c) tiles += ((s.phi_out - c + s.dp - 1) / s.dp + 3) / 4;
  return tiles;
}

std::size_t winograd_weight_size(const ConvShape& s) {
  return std::size_t{6} * static_cast<std::size_t>(s.kr) * static_cast<std::size_t>(s.kt) *
         static_cast<std::size_t>(s.cin) * static_cast<std::size_t>(s.cout);
}

std::size_t winograd_scratch_size(const ConvShape& s) {
  const std::size_t rows =
      static_cast<std::size_t>((s.r_out - 1) * s.sr + s.kr) * static_cast<std::size_t>(s.theta_size);
  const std::size_t tiles6 = std::size_t{6} * static_cast<std::size_t>(winograd_tiles(s));
  return rows * tiles6 * static_cast<std::size_t>(s.cin) + (tiles6 + 1) * static_cast<std::size_t>(s.cout);
}

// u = G g per (tap row, cin, cout), G the 6 x 3 matrix of F(4, 3) with points 0, 1, -1, 2, -2 and infinity.
void winograd_weights(const ConvShape& s, const float* weights, float* u) {
  static constexpr double kG[6][3] = {{1 / 4.0, 0, 0},
                                      {-1 / 6.0, -1 / 6.0, -1 / 6.0},
                                      {-1 / 6.0, 1 / 6.0, -1 / 6.0},
                                      {1 / 24.0, 1 / 12.0, 1 / 6.0},
                                      {1 / 24.0, -1 / 12.0, 1 / 6.0},
                                      {0, 0, 1}};
  const std::size_t tap = static_cast<std::size_t>(s.cin) * static_cast<std::size_t>(s.cout);
  const std::size_t rows = static_cast<std::size_t>(s.kr) * static_cast<std::size_t>(s.kt);
  for (std::size_t row = 0; row < rows; ++row)
    for (std::size_t i = 0; i < tap; ++i) {
      const float* g = weights + row * 3 * tap + i;
      for (int f = 0; f < 6; ++f)
        u[(static_cast<std::size_t>(f) * rows + row) * tap + i] =
            static_cast<float>(kG[f][0] * g[0] + kG[f][1] * g[tap] + kG[f][2] * g[2 * tap]);
    }
}

void log1p_scaled_portable(const float* in, float* out, std::size_t n, float scale) {
  for (std::size_t i = 0; i < n; ++i) out[i] = std::log1p(in[i] * scale);
}

bool has_avx2_fma() { return kernel_isa() >= CpuIsa::Avx2; }

bool has_avx512f() { return kernel_isa() >= CpuIsa::Avx512; }

#if !defined(__x86_64__)
// Never called (has_avx2_fma() is false): the portable loops stand in so that other CPUs link.
void conv_avx2(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out) {
  conv_portable(s, in, weights, bias, out);
}
void conv_winograd_avx2(const ConvShape&, const float*, const float*, const float*, float*, float*) {}
void log1p_scaled_avx2(const float* in, float* out, std::size_t n, float scale) {
  log1p_scaled_portable(in, out, n, scale);
}
RowKernel row_kernel_avx512(int, int) { return nullptr; }
#endif

}  // namespace spherenet::native
