// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The arithmetic of the native network (native_network.hpp), in builds of the same loops: portable C++
// (native_kernels.cpp), AVX2 + FMA (native_kernels_avx2.cpp) and the AVX-512 row kernels the AVX2 entry
// points call where the CPU has AVX-512F (native_kernels_avx512.cpp); each SIMD file is compiled with its
// instructions and called only on a CPU that has them. Plain arrays only: no Eigen or std templates may be
// instantiated in a SIMD translation unit, or the linker could hand its copy to the portable code.
#include <cstddef>

namespace spherenet::native {

/// One convolution over a padded channels-last input [r][theta][phi][cin] (theta_size x phi_size the
/// padded extents) into [r_out][theta_out][phi_out][cout]: out = bias + sum_taps w * in, then ReLU.
struct ConvShape {
  int cin = 0, cout = 0;
  int kr = 1, kt = 1, kp = 1;  // kernel: radial, theta, phi
  int sr = 1, st = 1;          // strides: radial, theta
  int dt = 1, dp = 1;          // dilations: theta, phi
  int theta_size = 0, phi_size = 0;
  int r_out = 0, theta_out = 0, phi_out = 0;
  // Padded theta rows [theta_lo, theta_hi) hold the input, the others are the zeros of theta padding:
  // the AVX2 kernels leave out the taps that read them (exact zeros), the portable one adds them.
  int theta_lo = 0, theta_hi = 1 << 30;
  // Padded phi cells [phi_lo, phi_lo + phi_in) are the input's own, the others wrap around it (read only by
  // conv_winograd_avx2, which takes the input unpadded).
  int phi_lo = 0, phi_in = 0;
  bool relu = false;
  // The AVX2 entry points run their products on the AVX-512 row kernels where one fits (cout % 16 == 0,
  // cin > 1): the same sums, 16 channels per instruction. Set only where has_avx512f().
  bool avx512 = false;
};

/// The theta taps [begin, end) of one output row that read input rows rather than theta padding.
struct TapRows {
  int begin = 0, end = 0;
};

/// One output row (fixed r and theta) over all phi cells: x_row its first input cell, y_row its first
/// output cell (native_row_kernel.hpp).
using RowKernel = void (*)(const ConvShape&, const float* x_row, const float* weights, const float* bias, float* y_row,
                           TapRows taps);
/// The AVX-512 row kernel for rows of `phi_out` cells and `cout` channels; nullptr where none fits
/// (cout % 16 != 0). Needs has_avx512f().
RowKernel row_kernel_avx512(int cout, int phi_out);
/// Whether the AVX2 entry points run this layer's rows on their single-input kernel (one input channel, at
/// most 64 tap rows), and whether on the AVX-512 row kernels (s.avx512, not single-input, cout % 16 == 0).
bool single_input_rows(const ConvShape& s);
bool avx512_rows(const ConvShape& s);

/// `weights` packed [kr][kt][kp][cin][cout], `bias` [cout].
void conv_portable(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out);
/// The same with AVX2 + FMA; needs cout % 8 == 0 and a CPU with both (has_avx2_fma()).
void conv_avx2(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out);

/// Winograd F(4, 3) along phi (Lavin and Gray, CVPR 2016): for a 3-tap phi kernel at any phi dilation d,
/// each run of 4 outputs of one residue class (phi mod d) comes from 6 transformed inputs, 6 products per
/// run where the direct sum has 12. The transformed weights u are [6][kr][kt][cin][cout], transformed
/// inputs [row][6][tile][cin]; a class with n outputs has ceil(n / 4) tiles, the last one moved back to
/// end at n (its overlap is computed twice). Outputs equal conv_portable's up to rounding (~1e-6 relative).
bool winograd_fits(const ConvShape& s);  // kp == 3, cin and cout % 8 == 0, >= 4 outputs per class, phi_in set
int winograd_tiles(const ConvShape& s);  // tiles of one row, all classes
std::size_t winograd_weight_size(const ConvShape& s);
std::size_t winograd_scratch_size(const ConvShape& s);  // floats of conv_winograd_avx2's scratch
void winograd_weights(const ConvShape& s, const float* weights, float* u);
/// The same layer as conv_avx2 (needs winograd_fits(s) and an AVX2 + FMA CPU), from the input without its
/// padding: [r][theta_hi - theta_lo][phi_in][cin].
void conv_winograd_avx2(const ConvShape& s, const float* in, const float* u, const float* bias, float* out,
                        float* scratch);

/// out[i] = log1p(in[i] * scale), for in[i] >= 0 (vote sums).
void log1p_scaled_portable(const float* in, float* out, std::size_t n, float scale);
void log1p_scaled_avx2(const float* in, float* out, std::size_t n, float scale);

/// Whether this CPU runs the AVX2 + FMA kernels.
bool has_avx2_fma();
/// Whether it also runs the AVX-512 row kernels (AVX-512F, with AVX2 + FMA).
bool has_avx512f();

}  // namespace spherenet::native
