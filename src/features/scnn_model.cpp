// SPDX-License-Identifier: BSD-3-Clause
// TorchScript spherical CNN runtime (libtorch, CPU). See scnn_model.hpp for the file contract and
// training/export_model.py for the writer side. Without libtorch (SPHERENET_WITH_TORCH=OFF) the class
// exists but its constructor throws, so an FPFH-only build links and says why SCNN is unavailable.
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/util/threads.hpp>

#ifndef SPHERENET_WITH_TORCH
namespace spherenet {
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
}  // namespace spherenet
#else

#include <omp.h>

#include <ATen/Parallel.h>
#include <caffe2/serialize/inline_container.h>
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

}  // namespace

ModelInfo read_model_info(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError("model file not found: " + path);
  std::string json;
  try {
    caffe2::serialize::PyTorchStreamReader archive(path);
    const std::string record = std::string("extra/") + kMetadataFile;
    if (archive.hasRecord(record)) {
      auto [data, size] = archive.getRecord(record);
      json.assign(static_cast<const char*>(data.get()), size);
    }
  } catch (const std::exception& e) {
    std::string what = e.what();
    throw InputError("model file " + path +
                     " is not a readable TorchScript archive: " + what.substr(0, what.find('\n')));
  }
  if (json.empty())
    throw InputError("model file " + path + " has no " + kMetadataFile +
                     " metadata (export it with training/export_model.py)");
  return parse_model_info(json, path);
}

struct ScnnModel::Impl {
  torch::jit::script::Module module;
  std::vector<int64_t> patch_shape;  // C, N_r', N_theta, N_phi
  int grid_size = 0;
  int threads = 1;
  bool bf16 = false;
  // The frozen forward graph compiled once for the plain interpreter. Module::forward would go through
  // libtorch's profiling executor, which profiles the first calls of every new input shape (the dry
  // run's batch of 1, full batches, the last partial batch) and re-optimises: seconds of first-call
  // cost, for no gain on a frozen CPU graph. Per model, so no global executor setting is touched.
  std::unique_ptr<torch::jit::Code> code;
  InputNormalisation input_norm;  // bf16: the file's input normalisation, done in forward() below
  mutable std::mutex mutex;       // describe() calls are serialised: one forward at a time

  // Runs the network on `b` patches; returns a contiguous float32 [b][D] tensor.
  torch::Tensor forward(const float* grids, int64_t b) const {
    std::vector<int64_t> shape{b};
    shape.insert(shape.end(), patch_shape.begin(), patch_shape.end());
    // from_blob does not copy; the network never writes to its input (in-place ReLUs act on conv outputs).
    torch::Tensor x;
    if (bf16 && input_norm.active()) {
      x = torch::empty(shape, torch::kBFloat16);
      input_norm.to_bf16(grids, static_cast<std::size_t>(b) * static_cast<std::size_t>(grid_size),
                         x.data_ptr<c10::BFloat16>(), threads);
    } else {
      x = torch::from_blob(const_cast<float*>(grids), shape, torch::kFloat32);
      if (bf16) x = x.to(torch::kBFloat16);
    }
    torch::jit::Stack stack{module._ivalue(), x};
    torch::jit::InterpreterState(*code).run(stack);
    return stack.back().toTensor().to(torch::kFloat32).contiguous();
  }
};

ScnnModel::ScnnModel(const std::string& path, InferenceConfig config, int num_threads)
    : path_(path), config_(config), impl_(std::make_unique<Impl>()) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError("model file not found: " + path);
  if (!fs::is_regular_file(path, ec)) throw InputError("model path is not a regular file: " + path);
  if (config_.batch_size <= 0) throw InputError("InferenceConfig.batch_size must be positive");

  impl_->threads = resolve_threads(num_threads);
  impl_->bf16 = config_.bf16;
  const ThreadScope threads(impl_->threads);
  torch::jit::ExtraFilesMap extra{{kMetadataFile, ""}};
  try {
    impl_->module = torch::jit::load(path, torch::kCPU, extra);
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));  // c10 errors append a long backtrace
    throw InputError("model file " + path + " is not a readable TorchScript archive: " + what);
  }
  if (extra[kMetadataFile].empty())
    throw InputError("model file " + path + " has no " + kMetadataFile +
                     " metadata (export it with training/export_model.py)");
  info_ = parse_model_info(extra[kMetadataFile], path);

  const VoxelConfig& v = info_.spheroid.voxel;
  impl_->patch_shape = {v.channels(), v.radial_bins_out(), v.n_theta, v.n_phi};
  impl_->grid_size = v.grid_size();
  impl_->module.eval();
  // bf16: the module's parameters and buffers and each input batch are converted to bfloat16 (CPU
  // autocast was no faster in training/bench_models.py, and a converted module freezes to bf16 constants).
  if (impl_->bf16) {
    impl_->module.to(torch::kBFloat16);
    if (config_.native_input_norm) impl_->input_norm = take_input_normalisation(impl_->module);
  }
  // Freezing inlines the weights and folds eval-mode BatchNorm into the convolutions (fewer passes over
  // the activations; results agree to ~1e-7). A module that cannot be frozen runs as it is.
  try {
    impl_->module = torch::jit::freeze(impl_->module);
  } catch (const std::exception&) {
  }
  try {
    const std::shared_ptr<torch::jit::Graph> graph = impl_->module.get_method("forward").graph()->copy();
    torch::jit::runRequiredPasses(graph);
    impl_->code = std::make_unique<torch::jit::Code>(graph, "forward");
  } catch (const std::exception& e) {
    std::string what = e.what();
    throw InputError("model file " + path +
                     ": its forward method cannot be compiled: " + what.substr(0, what.find('\n')));
  }

  // Dry run on one all-zero patch: catches bins that do not fit the network and wrong output widths
  // now, with the file name, instead of deep inside a registration run.
  const torch::InferenceMode guard;
  const std::vector<float> zeros(static_cast<size_t>(impl_->grid_size), 0.f);
  torch::Tensor y;
  try {
    y = impl_->forward(zeros.data(), 1);
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    std::ostringstream msg;
    msg << "model file " << path << ": forward on a 1 x " << v.channels() << " x " << v.radial_bins_out() << " x "
        << v.n_theta << " x " << v.n_phi << " grid (from " << kMetadataFile << ") failed: " << what;
    throw InputError(msg.str());
  }
  if (y.dim() != 2 || y.size(0) != 1 || y.size(1) != info_.descriptor_dim) {
    std::ostringstream msg;
    msg << "model file " << path << ": network output has shape " << y.sizes() << " but " << kMetadataFile
        << " says descriptor_dim " << info_.descriptor_dim;
    throw InputError(msg.str());
  }
}

ScnnModel::~ScnnModel() = default;

bool ScnnModel::native_input_norm() const { return impl_->input_norm.active(); }

DescriptorMatrix ScnnModel::describe(const float* grids, int num_patches) const {
  if (num_patches < 0) throw std::invalid_argument("ScnnModel::describe: negative patch count");
  DescriptorMatrix out(num_patches, info_.descriptor_dim);
  if (num_patches == 0) return out;
  if (grids == nullptr) throw std::invalid_argument("ScnnModel::describe: null grids");

  const std::lock_guard<std::mutex> lock(impl_->mutex);
  const ThreadScope threads(impl_->threads);
  const torch::InferenceMode guard;
  const int dim = info_.descriptor_dim;
  for (int first = 0; first < num_patches; first += config_.batch_size) {
    const int b = std::min(config_.batch_size, num_patches - first);
    const torch::Tensor y = impl_->forward(grids + static_cast<size_t>(first) * impl_->grid_size, b);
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

}  // namespace spherenet
#endif  // SPHERENET_WITH_TORCH
