// SPDX-License-Identifier: BSD-3-Clause
// The AVX-512 row kernels (compiled with -mavx512f -mavx2 -mfma, see native_kernels.hpp for what this file
// must not include): the shared row kernel (native_row_kernel.hpp) on 16-lane vectors, called by the AVX2
// entry points where the CPU has AVX-512F. With 32 zmm registers a block holds up to 24 accumulators: a
// whole row of 10 or 12 Winograd tiles, or 10 of the 40 phi cells of a direct layer, per weight load.
#include "features/native_kernels.hpp"
#include "features/native_row_kernel.hpp"

#include <immintrin.h>

namespace spherenet::native {
namespace {

struct Avx512 {
  using reg = __m512;
  static constexpr std::size_t lanes = 16;
  static reg load(const float* p) { return _mm512_loadu_ps(p); }
  static void store(float* p, reg v) { _mm512_storeu_ps(p, v); }
  static reg broadcast(const float* p) { return _mm512_set1_ps(*p); }
  static reg fmadd(reg a, reg b, reg c) { return _mm512_fmadd_ps(a, b, c); }
  // max(v, +0) as AVX2's (+0 for -0 and NaN); the masked form because GCC 12's _mm512_max_ps warns of its
  // own undefined pass-through operand.
  static reg relu(reg v) { return _mm512_maskz_max_ps(static_cast<__mmask16>(0xFFFF), v, _mm512_setzero_ps()); }
};

}  // namespace

RowKernel row_kernel_avx512(int cout, int phi_out) {
  if (cout % 16 != 0) return nullptr;
  const bool tens = phi_out % 10 == 0 || phi_out < 10;
  if ((cout / 16) % 2 == 0) return tens ? conv_row<Avx512, 10, 2> : conv_row<Avx512, 12, 2>;
  return tens ? conv_row<Avx512, 10, 1> : conv_row<Avx512, 12, 1>;
}

}  // namespace spherenet::native
