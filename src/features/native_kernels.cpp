// SPDX-License-Identifier: BSD-3-Clause
// The portable kernels: the reference the AVX2 ones are tested against, and the path of CPUs without AVX2.
#include "features/native_kernels.hpp"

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

void log1p_scaled_portable(const float* in, float* out, std::size_t n, float scale) {
  for (std::size_t i = 0; i < n; ++i) out[i] = std::log1p(in[i] * scale);
}

bool has_avx2_fma() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
#else
  return false;
#endif
}

#if !defined(__x86_64__)
// Never called (has_avx2_fma() is false): the portable loops stand in so that other CPUs link.
void conv_avx2(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out) {
  conv_portable(s, in, weights, bias, out);
}
void log1p_scaled_avx2(const float* in, float* out, std::size_t n, float scale) {
  log1p_scaled_portable(in, out, n, scale);
}
#endif

}  // namespace spherenet::native
