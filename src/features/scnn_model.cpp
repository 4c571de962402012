// SPDX-License-Identifier: BSD-3-Clause
// ScnnModel's torch-free half: argument checks, the metadata, the choice of engine, and the native network
// (native_network.hpp). The libtorch runtime lives in libspherenet_scnn.so, opened with dlopen only when a
// model runs on it (scnn_plugin.hpp says why). Without libtorch (SPHERENET_WITH_TORCH=OFF) models with a
// native form still run; the others throw InputError saying why.
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/util/paths.hpp>
#include <spherenet/util/threads.hpp>

#include "features/model_archive.hpp"
#include "features/native_network.hpp"
#include "features/scnn_plugin.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace spherenet {

NetworkEngine parse_network_engine(const std::string& name) {
  if (name == "auto") return NetworkEngine::Auto;
  if (name == "native") return NetworkEngine::Native;
  if (name == "libtorch") return NetworkEngine::Libtorch;
  throw InputError("unknown network engine '" + name + "' (auto, native, libtorch)");
}

std::string to_string(NetworkEngine engine) {
  switch (engine) {
    case NetworkEngine::Native: return "native";
    case NetworkEngine::Libtorch: return "libtorch";
    case NetworkEngine::Auto: break;
  }
  return "auto";
}

namespace {

ModelInfo model_info_of(const ModelArchive& archive, const std::string& path) {
  const auto json = archive.extra(kModelMetadataFile);
  if (!json || json->empty())
    throw InputError("model file " + path + " has no " + kModelMetadataFile +
                     " metadata (export it with training/export_model.py)");
  return parse_model_info(*json, path);
}

void check_model_path(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError("model file not found: " + path);
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError("model path is not a regular file: " + path);
}

#ifdef SPHERENET_WITH_TORCH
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
#endif

}  // namespace

struct ScnnModel::Impl {
  std::unique_ptr<NativeNetwork> native;
  std::unique_ptr<scnn_plugin::Network> torch;  // when the native network does not run this model
  int threads = 1;
};

ScnnModel::ScnnModel(const std::string& path, InferenceConfig config, int num_threads)
    : path_(path), config_(config), impl_(std::make_unique<Impl>()) {
  check_model_path(path);
  if (config_.batch_size <= 0) throw InputError("InferenceConfig.batch_size must be positive");
  const ModelArchive archive(path);
  info_ = model_info_of(archive, path);
  impl_->threads = resolve_threads(num_threads);
#ifdef SPHERENET_WITH_TORCH
  const bool want_native =
      config_.engine == NetworkEngine::Native || (config_.engine == NetworkEngine::Auto && !config_.bf16);
#else
  const bool want_native = config_.engine != NetworkEngine::Libtorch;  // bf16 is libtorch's
#endif
  if (want_native) {
    if (const auto record = archive.extra(kNativeRecordFile)) {
      impl_->native = std::make_unique<NativeNetwork>(*record, path, info_);
      return;
    }
    if (config_.engine == NetworkEngine::Native)
      throw InputError("model file " + path + " has no native form (" + kNativeRecordFile +
                       "; add it with training/native_form.py)");
  }
#ifdef SPHERENET_WITH_TORCH
  impl_->torch = plugin().load(path, config_, impl_->threads);
  info_ = impl_->torch->info();
#else
  throw InputError("model file " + path +
                   " runs only on libtorch (it has no native form, or bf16 / the libtorch engine was asked for), "
                   "and this spherenet was built without libtorch (SPHERENET_WITH_TORCH=OFF); add the native "
                   "form with training/native_form.py or use the fpfh descriptor");
#endif
}

ScnnModel::~ScnnModel() = default;

std::string ScnnModel::engine() const {
  if (impl_->native) return std::string("native ") + impl_->native->kernels();
  return config_.bf16 ? "libtorch bf16" : "libtorch fp32";
}

bool ScnnModel::native_input_norm() const { return impl_->torch && impl_->torch->native_input_norm(); }

DescriptorMatrix ScnnModel::describe(const float* grids, int num_patches) const {
  if (num_patches < 0) throw std::invalid_argument("ScnnModel::describe: negative patch count");
  if (num_patches == 0) return DescriptorMatrix(0, info_.descriptor_dim);
  if (grids == nullptr) throw std::invalid_argument("ScnnModel::describe: null grids");
  if (impl_->native) return impl_->native->describe(grids, num_patches, impl_->threads);
  return impl_->torch->describe(grids, num_patches);
}

bool model_has_native_form(const std::string& path) {
  check_model_path(path);
  return ModelArchive(path).extra(kNativeRecordFile).has_value();
}

ModelInfo read_model_info(const std::string& path) {
  check_model_path(path);
  return model_info_of(ModelArchive(path), path);
}

}  // namespace spherenet
