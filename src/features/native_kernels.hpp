// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The arithmetic of the native network (native_network.hpp), in two builds of the same loops: portable
// C++ (native_kernels.cpp) and AVX2 + FMA (native_kernels_avx2.cpp, compiled with those instructions
// and called only on a CPU that has them). Plain arrays only: no Eigen or std templates may be
// instantiated in the AVX2 translation unit, or the linker could hand its copy to the portable code.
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
  bool relu = false;
};

/// `weights` packed [kr][kt][kp][cin][cout], `bias` [cout].
void conv_portable(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out);
/// The same with AVX2 + FMA; needs cout % 8 == 0 and a CPU with both (has_avx2_fma()).
void conv_avx2(const ConvShape& s, const float* in, const float* weights, const float* bias, float* out);

/// out[i] = log1p(in[i] * scale), for in[i] >= 0 (vote sums).
void log1p_scaled_portable(const float* in, float* out, std::size_t n, float scale);
void log1p_scaled_avx2(const float* in, float* out, std::size_t n, float scale);

/// Whether this CPU runs the AVX2 + FMA kernels.
bool has_avx2_fma();

}  // namespace spherenet::native
