// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The SCNN network run by spherenet's own kernels, without libtorch: the training-form convolutions with
// BatchNorm folded in, read from the model file's "spherenet_native.bin" record (the format is in
// training/native_form.py, which writes it). Per patch: the input normalisation, each layer's spherical
// padding (phi wraps around, theta gets zeros) and convolution in channels-last layout, global max, L2. On
// AVX2 a layer that native::winograd_fits runs as conv_winograd_avx2, its weights transformed at load; on
// AVX-512F the products of the layers with 16k output channels run 16 lanes wide.
#include <spherenet/types.hpp>

#include "features/native_kernels.hpp"

#include <string>
#include <vector>

namespace spherenet {

struct ModelInfo;

/// The extra file of a model archive that holds the native form.
inline constexpr const char* kNativeRecordFile = "spherenet_native.bin";

class NativeNetwork {
 public:
  /// Parses `record` (file `path`, named in errors) and checks it against the file's metadata (grid,
  /// descriptor width); InputError for anything inconsistent.
  NativeNetwork(const std::string& record, const std::string& path, const ModelInfo& info);

  /// As ScnnModel::describe: `num_patches` grids back to back, rows L2-normalised; `threads` >= 1.
  DescriptorMatrix describe(const float* grids, int num_patches, int threads) const;
  /// "avx512-fma" (some layer runs 16 lanes wide), "avx2-fma" or "portable": the kernels this model runs here.
  const char* kernels() const;

 private:
  struct Layer {
    native::ConvShape shape;
    int theta_in = 0, phi_in = 0;          // unpadded input extents
    int pad_theta_lo = 0, pad_phi_lo = 0;  // zeros before theta, wrapped cells before phi
    int pad_theta_hi = 0, pad_phi_hi = 0;
    std::vector<float> weights;  // [kr][kt][kp][cin][cout]
    std::vector<float> bias;
    std::vector<float> winograd;  // the weights transformed for conv_winograd_avx2; empty: the direct kernels
    bool vectorised = false;      // cout % 8 == 0 on an AVX2 CPU
  };
  struct Scratch;
  void read_layers(const std::string& record, const std::string& path);
  void forward(const float* grid, Scratch& scratch, float* descriptor) const;

  int channels_ = 0, radial_ = 0, theta_ = 0, phi_ = 0;
  int norm_ = 0;  // 0 none, 1 x * scale, 2 log1p(x * scale)
  float scale_ = 1.f;
  std::size_t largest_ = 0;           // floats of the largest padded input or output of a layer
  std::size_t winograd_scratch_ = 0;  // floats of the largest Winograd layer's scratch
  std::vector<Layer> layers_;
};

}  // namespace spherenet
