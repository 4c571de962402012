// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The register-blocked row kernel of the native network's convolutions, written once over a vector type V
// and instantiated by the SIMD translation units, each with its own V (native_kernels_avx2.cpp: 8 lanes,
// native_kernels_avx512.cpp: 16). V supplies `reg`, `lanes` and load / store / broadcast / fmadd / relu.
// Include it only from a file compiled for V's instructions: every function here is a template over V, so
// no other translation unit can be handed its code.
//
// A block keeps NP output cells x COV vectors of output channels in registers and streams every tap and
// input channel through them: each input value is broadcast once per block and each weight vector loaded
// once per block, so the loop is bound by the FMA units, not by loads. Each output's sum is the same chain
// of FMAs (taps, then input channels, in order) whatever V, NP and COV are, so every instantiation gives
// the same bits.
#include "features/native_kernels.hpp"

#include <cstddef>

namespace spherenet::native {

template <class V, int NP, int COV>
void conv_block(const ConvShape& s, const float* x0, const float* weights, int co0, const float* bias, float* y,
                TapRows taps) {
  using Index = std::size_t;
  using Reg = typename V::reg;
  Reg acc[NP][COV];
#pragma GCC unroll 4
  for (int v = 0; v < COV; ++v) {
    const Reg b = V::load(bias + co0 + V::lanes * static_cast<Index>(v));
#pragma GCC unroll 24
    for (int k = 0; k < NP; ++k) acc[k][v] = b;
  }
  const Index cin = static_cast<Index>(s.cin), cout = static_cast<Index>(s.cout);
  const Index row = static_cast<Index>(s.phi_size) * cin, plane = static_cast<Index>(s.theta_size) * row;
  for (int j = 0; j < s.kr; ++j)
    for (int a = taps.begin; a < taps.end; ++a) {
      const float* w = weights + co0 + static_cast<Index>((j * s.kt + a) * s.kp) * cin * cout;
      for (int b = 0; b < s.kp; ++b) {
        const float* x = x0 + static_cast<Index>(j) * plane + static_cast<Index>(a * s.dt) * row +
                         static_cast<Index>(b * s.dp) * cin;
        for (Index ci = 0; ci < cin; ++ci, w += cout) {
          Reg wv[COV];
#pragma GCC unroll 4
          for (int v = 0; v < COV; ++v) wv[v] = V::load(w + V::lanes * static_cast<Index>(v));
#pragma GCC unroll 24
          for (int k = 0; k < NP; ++k) {
            const Reg xk = V::broadcast(x + static_cast<Index>(k) * cin + ci);
#pragma GCC unroll 4
            for (int v = 0; v < COV; ++v) acc[k][v] = V::fmadd(xk, wv[v], acc[k][v]);
          }
        }
      }
    }
#pragma GCC unroll 24
  for (int k = 0; k < NP; ++k)
#pragma GCC unroll 4
    for (int v = 0; v < COV; ++v)
      V::store(y + static_cast<Index>(k) * cout + static_cast<Index>(co0) + V::lanes * static_cast<Index>(v),
               s.relu ? V::relu(acc[k][v]) : acc[k][v]);
}

// The last `count` (< NP) cells of a row as one block of that many: one cell at a time, each weight
// vector would feed a single chain of dependent FMAs, several times slower. A cell's sum is the same
// chain of FMAs in any block, so the outputs do not change.
template <class V, int NP, int COV>
void conv_rest(int count, const ConvShape& s, const float* x, const float* weights, int co0, const float* bias,
               float* y, TapRows taps) {
  if constexpr (NP > 1) {
    if (count == NP - 1) return conv_block<V, NP - 1, COV>(s, x, weights, co0, bias, y, taps);
    conv_rest<V, NP - 1, COV>(count, s, x, weights, co0, bias, y, taps);
  }
}

// One output row (fixed r and theta) over all phi cells: blocks of NP cells, then one block of the rest.
template <class V, int NP, int COV>
void conv_row(const ConvShape& s, const float* x_row, const float* weights, const float* bias, float* y_row,
              TapRows taps) {
  using Index = std::size_t;
  const Index cin = static_cast<Index>(s.cin), cout = static_cast<Index>(s.cout);
  for (int co0 = 0; co0 < s.cout; co0 += static_cast<int>(V::lanes) * COV) {
    int po = 0;
    for (; po + NP <= s.phi_out; po += NP)
      conv_block<V, NP, COV>(s, x_row + static_cast<Index>(po) * cin, weights, co0, bias,
                             y_row + static_cast<Index>(po) * cout, taps);
    if (po < s.phi_out)
      conv_rest<V, NP, COV>(s.phi_out - po, s, x_row + static_cast<Index>(po) * cin, weights, co0, bias,
                            y_row + static_cast<Index>(po) * cout, taps);
  }
}

}  // namespace spherenet::native
