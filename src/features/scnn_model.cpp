// SPDX-License-Identifier: BSD-3-Clause
// ScnnModel's torch-free half: argument checks, then the libtorch runtime in libspherenet_scnn.so, opened
// with dlopen on first use (scnn_plugin.hpp says why). Without libtorch (SPHERENET_WITH_TORCH=OFF) the
// class exists but its constructor throws, so an FPFH-only build links and says why SCNN is unavailable.
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/util/paths.hpp>
#include <spherenet/util/threads.hpp>

#include "features/scnn_plugin.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace spherenet {

#ifndef SPHERENET_WITH_TORCH
struct ScnnModel::Impl {};
ScnnModel::ScnnModel(const std::string& path, InferenceConfig config, int num_threads) : path_(path), config_(config) {
  throw InputError(
      "this spherenet was built without libtorch (SPHERENET_WITH_TORCH=OFF): the scnn descriptor "
      "is not available; use the fpfh descriptor or rebuild with -DSPHERENET_WITH_TORCH=ON");
}
ScnnModel::~ScnnModel() = default;
DescriptorMatrix ScnnModel::describe(const float*, int) const {
  throw std::logic_error("ScnnModel::describe without libtorch");
}
bool ScnnModel::native_input_norm() const { return false; }
ModelInfo read_model_info(const std::string&) {
  throw InputError("this spherenet was built without libtorch (SPHERENET_WITH_TORCH=OFF): no scnn model can be read");
}
#else

namespace {

// $SPHERENET_SCNN_PLUGIN (another build of the plugin, or a test's missing one), else the plugin beside
// libspherenet, where the build tree and the install both put it.
std::string plugin_path() {
  if (const char* env = std::getenv("SPHERENET_SCNN_PLUGIN"); env != nullptr && *env != '\0') return env;
  const std::string dir = library_directory();
  return dir.empty() ? scnn_plugin::kLibraryFile : dir + "/" + scnn_plugin::kLibraryFile;
}

[[noreturn]] void plugin_error(const std::string& why) {
  throw InputError(std::string("the scnn descriptor needs ") + scnn_plugin::kLibraryFile +
                   " (spherenet's libtorch part), " + why +
                   "; use --descriptor fpfh or install the plugin beside libspherenet.so (a build with "
                   "-DSPHERENET_WITH_TORCH=ON installs it)");
}

// Never closed: libtorch keeps thread pools and atexit handlers that must outlive every model.
const scnn_plugin::Runtime* open_plugin() {
  const std::string path = plugin_path();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* why = dlerror();
    plugin_error("which could not be loaded (" + std::string(why != nullptr ? why : path) + ")");
  }
  const auto entry = reinterpret_cast<scnn_plugin::EntryPoint>(dlsym(handle, scnn_plugin::kEntryPoint));
  if (entry == nullptr) plugin_error("but " + path + " does not export " + scnn_plugin::kEntryPoint);
  const scnn_plugin::Runtime* runtime = entry(scnn_plugin::kAbiVersion);
  if (runtime == nullptr) plugin_error("but " + path + " was built for another version of libspherenet");
  return runtime;
}

// Opened once, on the first call; a failed open throws and is retried by the next call.
const scnn_plugin::Runtime& plugin() {
  static const scnn_plugin::Runtime* const runtime = open_plugin();
  return *runtime;
}

}  // namespace

struct ScnnModel::Impl {
  std::unique_ptr<scnn_plugin::Network> network;
};

ScnnModel::ScnnModel(const std::string& path, InferenceConfig config, int num_threads)
    : path_(path), config_(config), impl_(std::make_unique<Impl>()) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError("model file not found: " + path);
  if (!fs::is_regular_file(path, ec)) throw InputError("model path is not a regular file: " + path);
  if (config_.batch_size <= 0) throw InputError("InferenceConfig.batch_size must be positive");
  impl_->network = plugin().load(path, config_, resolve_threads(num_threads));
  info_ = impl_->network->info();
}

ScnnModel::~ScnnModel() = default;

bool ScnnModel::native_input_norm() const { return impl_->network->native_input_norm(); }

DescriptorMatrix ScnnModel::describe(const float* grids, int num_patches) const {
  if (num_patches < 0) throw std::invalid_argument("ScnnModel::describe: negative patch count");
  if (num_patches == 0) return DescriptorMatrix(0, info_.descriptor_dim);
  if (grids == nullptr) throw std::invalid_argument("ScnnModel::describe: null grids");
  return impl_->network->describe(grids, num_patches);
}

ModelInfo read_model_info(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError("model file not found: " + path);
  return plugin().read_model_info(path);
}

#endif  // SPHERENET_WITH_TORCH
}  // namespace spherenet
