// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The boundary between libspherenet and its libtorch half, libspherenet_scnn.so (scnn_torch.cpp).
// libspherenet does not link libtorch: loading it costs most of a second, which every program start
// (--help, FPFH runs) would pay. ScnnModel opens the plugin with dlopen on first use and reaches it only
// through these classes. Both sides are built from one source tree by one compiler, so C++ types and
// exceptions (InputError) cross the boundary as they are; kAbiVersion guards against a stale plugin.
#include <spherenet/features/scnn_model.hpp>

#include <memory>
#include <string>

namespace spherenet::scnn_plugin {

/// Bump whenever a class below or a type it passes changes.
inline constexpr int kAbiVersion = 2;
inline constexpr const char* kLibraryFile = "libspherenet_scnn.so";
/// The plugin's one exported symbol: `const Runtime* spherenet_scnn_runtime(int abi_version)`, null when
/// abi_version is not the plugin's.
inline constexpr const char* kEntryPoint = "spherenet_scnn_runtime";

/// One loaded network (ScnnModel's implementation).
class Network {
 public:
  virtual ~Network() = default;
  virtual const ModelInfo& info() const = 0;
  virtual bool native_input_norm() const = 0;
  /// As ScnnModel::describe, for num_patches > 0 and non-null grids (checked by the caller).
  virtual DescriptorMatrix describe(const float* grids, int num_patches) const = 0;
};

/// The plugin's entry: loads networks. One static instance, never freed.
class Runtime {
 public:
  /// As ScnnModel's constructor, for a regular file and a positive batch size; `threads` >= 1.
  virtual std::unique_ptr<Network> load(const std::string& path, const InferenceConfig& config, int threads) const = 0;

 protected:
  ~Runtime() = default;
};

using EntryPoint = const Runtime* (*)(int abi_version);

}  // namespace spherenet::scnn_plugin
