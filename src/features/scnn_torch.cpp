// SPDX-License-Identifier: BSD-3-Clause
// TorchScript spherical CNN runtime (libtorch, CPU): the plugin libspherenet_scnn.so, which libspherenet
// loads on first use of the SCNN descriptor (scnn_plugin.hpp says why). See scnn_model.hpp for the file
// contract and training/export_model.py for the writer side.
#include "features/scnn_plugin.hpp"

#include <omp.h>

#include <ATen/Parallel.h>
#include <torch/csrc/jit/runtime/graph_executor.h>
#include <torch/csrc/jit/runtime/interpreter.h>
#include <torch/script.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace spherenet {
namespace {

constexpr const char* kMetadataFile = kModelMetadataFile;

// Sets libtorch's intra-op thread count for the scope and restores the caller's afterwards. With the
// OpenMP backend (Debian) this also sets the calling thread's omp nthreads ICV, so restoring keeps the
// rest of the application's OpenMP loops as they were.
// libtorch's own count can start below OpenMP's (Debian's starts at 1), so restoring it alone would
// leave the caller's OpenMP loops single-threaded: the OpenMP setting is restored separately.
class ThreadScope {
 public:
  // omp first: libtorch's lazy pool start-up inside at::get_num_threads() may lower it.
  explicit ThreadScope(int n) : previous_omp_(omp_get_max_threads()), previous_(at::get_num_threads()) {
    if (n != previous_) at::set_num_threads(n);
  }
  ~ThreadScope() {
    if (at::get_num_threads() != previous_) at::set_num_threads(previous_);
    omp_set_num_threads(previous_omp_);
  }

 private:
  int previous_omp_;
  int previous_;
};

// The model file's input normalisation (training/model_io.py InputNorm: x -> log1p(x * scale)), done
// here for bf16 inference instead of by three libtorch passes over the whole batch (cast, multiply,
// log1p: a fifth to a quarter of the compact networks' time, training/bench_network_overheads.py).
// After the input's rounding to bf16, the result of those bf16 ops depends only on its 16 bits: a table
// of all 65,536 answers, computed at load by the very ops the graph runs (aten::mul by the scalar, then
// aten::log1p, in bf16), maps every cell in one lookup, so the network sees the same input bit for bit.
class InputNormalisation {
 public:
  InputNormalisation() = default;
  InputNormalisation(bool mul, double scale, bool log) : table_(1u << 16) {
    std::vector<std::int16_t> bits(table_.size());
    std::iota(bits.begin(), bits.end(), std::numeric_limits<std::int16_t>::min());
    torch::Tensor t = torch::from_blob(bits.data(), {static_cast<int64_t>(bits.size())}, torch::kInt16)
                          .view(torch::kBFloat16);  // every bf16 bit pattern once
    if (mul) t = torch::mul(t, scale);
    if (log) t = torch::log1p(t);
    t = t.contiguous();
    const auto* out = t.data_ptr<c10::BFloat16>();
    for (std::size_t i = 0; i < bits.size(); ++i) table_[static_cast<std::uint16_t>(bits[i])] = out[i].x;
  }
  bool active() const { return !table_.empty(); }

  void to_bf16(const float* in, std::size_t n, c10::BFloat16* out, int threads) const {
    const std::uint16_t* table = table_.data();
    const auto count = static_cast<std::int64_t>(n);
#pragma omp parallel for num_threads(threads) schedule(static)
    for (std::int64_t i = 0; i < count; ++i)
      out[i] = c10::BFloat16(table[bf16_bits(in[i])], c10::BFloat16::from_bits());
  }

 private:
  // c10::BFloat16's float -> bf16 rounding (nearest even; NaN -> the canonical quiet NaN), inlined.
  static std::uint16_t bf16_bits(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    if ((u & 0x7fffffffu) > 0x7f800000u) return 0x7fc0;
    return static_cast<std::uint16_t>((u + 0x7fffu + ((u >> 16) & 1u)) >> 16);
  }
  std::vector<std::uint16_t> table_;  // bf16 bits of the input -> bf16 bits of the normalised input
};

// Takes an InputNorm's steps out of `module` (its flags set false before freezing) when it has them.
InputNormalisation take_input_normalisation(torch::jit::script::Module& module) {
  if (!module.hasattr("mul") || !module.hasattr("log") || !module.hasattr("scale") || !module.hasattr("net")) return {};
  const c10::IValue mul = module.attr("mul"), log = module.attr("log"), scale = module.attr("scale");
  if (!mul.isBool() || !log.isBool() || !scale.isDouble()) return {};
  module.setattr("mul", false);
  module.setattr("log", false);
  return {mul.toBool(), scale.toDouble(), log.toBool()};
}

// The first line of a libtorch error: c10 errors append a long backtrace.
std::string first_line(const std::exception& e) {
  const std::string what = e.what();
  return what.substr(0, what.find('\n'));
}

class TorchNetwork final : public scnn_plugin::Network {
 public:
  TorchNetwork(const std::string& path, const InferenceConfig& config, int threads);

  const ModelInfo& info() const override { return info_; }
  bool native_input_norm() const override { return input_norm_.active(); }
  DescriptorMatrix describe(const float* grids, int num_patches) const override;

 private:
  void load_module(const std::string& path);
  void compile_forward(const std::string& path);
  void check_dry_run(const std::string& path) const;
  torch::Tensor forward(const float* grids, int64_t b) const;

  ModelInfo info_;
  int batch_size_ = 1;
  torch::jit::script::Module module_;
  std::vector<int64_t> patch_shape_;  // C, N_r', N_theta, N_phi
  int grid_size_ = 0;
  int threads_ = 1;
  bool bf16_ = false;
  // The frozen forward graph compiled once for the plain interpreter. Module::forward would go through
  // libtorch's profiling executor, which profiles the first calls of every new input shape (the dry
  // run's batch of 1, full batches, the last partial batch) and re-optimises: seconds of first-call
  // cost, for no gain on a frozen CPU graph. Per model, so no global executor setting is touched.
  std::unique_ptr<torch::jit::Code> code_;
  InputNormalisation input_norm_;  // bf16: the file's input normalisation, done in forward() below
  mutable std::mutex mutex_;       // describe() calls are serialised: one forward at a time
};

TorchNetwork::TorchNetwork(const std::string& path, const InferenceConfig& config, int threads)
    : batch_size_(config.batch_size), threads_(threads), bf16_(config.bf16) {
  const ThreadScope scope(threads_);
  load_module(path);
  const VoxelConfig& v = info_.spheroid.voxel;
  patch_shape_ = {v.channels(), v.radial_bins_out(), v.n_theta, v.n_phi};
  grid_size_ = v.grid_size();
  module_.eval();
  // bf16: the module's parameters and buffers and each input batch are converted to bfloat16 (CPU
  // autocast was no faster in training/bench_models.py, and a converted module freezes to bf16 constants).
  if (bf16_) {
    module_.to(torch::kBFloat16);
    if (config.native_input_norm) input_norm_ = take_input_normalisation(module_);
  }
  // Freezing inlines the weights and folds eval-mode BatchNorm into the convolutions (fewer passes over
  // the activations; results agree to ~1e-7). A module that cannot be frozen runs as it is.
  try {
    module_ = torch::jit::freeze(module_);
  } catch (const std::exception&) {
  }
  compile_forward(path);
  check_dry_run(path);
}

// Loads the archive and its metadata (info_).
void TorchNetwork::load_module(const std::string& path) {
  torch::jit::ExtraFilesMap extra{{kMetadataFile, ""}};
  try {
    module_ = torch::jit::load(path, torch::kCPU, extra);
  } catch (const std::exception& e) {
    throw InputError("model file " + path + " is not a readable TorchScript archive: " + first_line(e));
  }
  if (extra[kMetadataFile].empty())
    throw InputError("model file " + path + " has no " + kMetadataFile +
                     " metadata (export it with training/export_model.py)");
  info_ = parse_model_info(extra[kMetadataFile], path);
}

void TorchNetwork::compile_forward(const std::string& path) {
  try {
    const std::shared_ptr<torch::jit::Graph> graph = module_.get_method("forward").graph()->copy();
    torch::jit::runRequiredPasses(graph);
    code_ = std::make_unique<torch::jit::Code>(graph, "forward");
  } catch (const std::exception& e) {
    throw InputError("model file " + path + ": its forward method cannot be compiled: " + first_line(e));
  }
}

// Dry run on one all-zero patch: catches bins that do not fit the network and wrong output widths
// now, with the file name, instead of deep inside a registration run.
void TorchNetwork::check_dry_run(const std::string& path) const {
  const VoxelConfig& v = info_.spheroid.voxel;
  const torch::InferenceMode guard;
  const std::vector<float> zeros(static_cast<size_t>(grid_size_), 0.f);
  torch::Tensor y;
  try {
    y = forward(zeros.data(), 1);
  } catch (const std::exception& e) {
    std::ostringstream msg;
    msg << "model file " << path << ": forward on a 1 x " << v.channels() << " x " << v.radial_bins_out() << " x "
        << v.n_theta << " x " << v.n_phi << " grid (from " << kMetadataFile << ") failed: " << first_line(e);
    throw InputError(msg.str());
  }
  if (y.dim() != 2 || y.size(0) != 1 || y.size(1) != info_.descriptor_dim) {
    std::ostringstream msg;
    msg << "model file " << path << ": network output has shape " << y.sizes() << " but " << kMetadataFile
        << " says descriptor_dim " << info_.descriptor_dim;
    throw InputError(msg.str());
  }
}

// Runs the network on `b` patches; returns a contiguous float32 [b][D] tensor.
torch::Tensor TorchNetwork::forward(const float* grids, int64_t b) const {
  std::vector<int64_t> shape{b};
  shape.insert(shape.end(), patch_shape_.begin(), patch_shape_.end());
  // from_blob does not copy; the network never writes to its input (in-place ReLUs act on conv outputs).
  torch::Tensor x;
  if (bf16_ && input_norm_.active()) {
    x = torch::empty(shape, torch::kBFloat16);
    input_norm_.to_bf16(grids, static_cast<std::size_t>(b) * static_cast<std::size_t>(grid_size_),
                        x.data_ptr<c10::BFloat16>(), threads_);
  } else {
    x = torch::from_blob(const_cast<float*>(grids), shape, torch::kFloat32);
    if (bf16_) x = x.to(torch::kBFloat16);
  }
  torch::jit::Stack stack{module_._ivalue(), x};
  torch::jit::InterpreterState(*code_).run(stack);
  return stack.back().toTensor().to(torch::kFloat32).contiguous();
}

DescriptorMatrix TorchNetwork::describe(const float* grids, int num_patches) const {
  DescriptorMatrix out(num_patches, info_.descriptor_dim);
  const std::lock_guard<std::mutex> lock(mutex_);
  const ThreadScope threads(threads_);
  const torch::InferenceMode guard;
  const int dim = info_.descriptor_dim;
  for (int first = 0; first < num_patches; first += batch_size_) {
    const int b = std::min(batch_size_, num_patches - first);
    const torch::Tensor y = forward(grids + static_cast<size_t>(first) * grid_size_, b);
    const float* src = y.data_ptr<float>();
    for (int i = 0; i < b; ++i) {
      auto row = out.row(first + i);
      row = Eigen::Map<const Eigen::RowVectorXf>(src + static_cast<size_t>(i) * dim, dim);
      // The network normalises already; again here so that bf16 rounding (or a model that forgot)
      // still yields unit rows. An all-zero row (dead network) stays zero rather than NaN.
      const float n = row.norm();
      if (n > 0.f) row /= n;
    }
  }
  return out;
}

class TorchRuntime final : public scnn_plugin::Runtime {
 public:
  std::unique_ptr<scnn_plugin::Network> load(const std::string& path, const InferenceConfig& config,
                                             int threads) const override {
    return std::make_unique<TorchNetwork>(path, config, threads);
  }
};

}  // namespace
}  // namespace spherenet

extern "C" __attribute__((visibility("default"))) const spherenet::scnn_plugin::Runtime* spherenet_scnn_runtime(
    int abi_version) {
  static const spherenet::TorchRuntime runtime{};
  return abi_version == spherenet::scnn_plugin::kAbiVersion ? &runtime : nullptr;
}
