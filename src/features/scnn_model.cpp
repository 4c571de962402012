// TorchScript spherical CNN runtime (libtorch, CPU). See scnn_model.hpp for the file contract and
// training/export_model.py for the writer side.
#include <spherenet/features/scnn_model.hpp>

#include <dlfcn.h>
#include <omp.h>

#include <ATen/Parallel.h>
#include <torch/script.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace spherenet {
namespace {

constexpr const char* kMetadataFile = "spherenet.json";

// ------------------------------------------------------------------ flat JSON (metadata only)
// One object of "key": value pairs; values are numbers, strings, true/false or null. No nesting:
// the metadata contract is flat on purpose, so this is all the JSON the runtime needs.
struct JsonValue {
  enum Kind { kNumber, kString, kBool, kNull } kind = kNull;
  double number = 0.0;
  std::string text;
  bool boolean = false;
};
using JsonObject = std::map<std::string, JsonValue>;

class FlatJsonParser {
 public:
  explicit FlatJsonParser(const std::string& s) : s_(s) {}

  JsonObject parse() {
    JsonObject obj;
    expect('{');
    skip_ws();
    if (peek() == '}') {
      ++i_;
    } else {
      for (;;) {
        skip_ws();
        std::string key = parse_string();
        expect(':');
        obj[key] = parse_value();
        skip_ws();
        if (peek() == ',') { ++i_; continue; }
        expect('}');
        break;
      }
    }
    skip_ws();
    if (i_ != s_.size()) fail("trailing characters after the object");
    return obj;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(what + " at offset " + std::to_string(i_));
  }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void skip_ws() { while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_; }
  void expect(char c) {
    skip_ws();
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  bool consume(const char* word) {
    const std::string w(word);
    if (s_.compare(i_, w.size(), w) != 0) return false;
    i_ += w.size();
    return true;
  }
  std::string parse_string() {
    expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\\') {
        if (i_ >= s_.size()) fail("unterminated escape");
        const char e = s_[i_++];
        switch (e) {
          case '"': case '\\': case '/': out += e; break;
          case 'n': out += '\n'; break;
          case 't': out += '\t'; break;
          case 'r': out += '\r'; break;
          case 'b': out += '\b'; break;
          case 'f': out += '\f'; break;
          case 'u':  // metadata is ASCII; keep the escape verbatim rather than decode UTF-16
            if (i_ + 4 > s_.size()) fail("short \\u escape");
            out += "\\u" + s_.substr(i_, 4);
            i_ += 4;
            break;
          default: fail("bad escape");
        }
      } else {
        out += c;
      }
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return out;
  }
  JsonValue parse_value() {
    skip_ws();
    JsonValue v;
    const char c = peek();
    if (c == '"') {
      v.kind = JsonValue::kString;
      v.text = parse_string();
    } else if (consume("true")) {
      v.kind = JsonValue::kBool;
      v.boolean = true;
    } else if (consume("false")) {
      v.kind = JsonValue::kBool;
    } else if (consume("null")) {
      v.kind = JsonValue::kNull;
    } else if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) {
      const char* begin = s_.c_str() + i_;
      char* end = nullptr;
      v.kind = JsonValue::kNumber;
      v.number = std::strtod(begin, &end);
      if (end == begin) fail("bad number");
      i_ += static_cast<size_t>(end - begin);
    } else {
      fail("unsupported value (only numbers, strings, bools and null; no nesting)");
    }
    return v;
  }

  const std::string& s_;
  size_t i_ = 0;
};

// ------------------------------------------------------------------ metadata -> ModelInfo
class MetaReader {
 public:
  MetaReader(const JsonObject& obj, const std::string& path) : obj_(obj), path_(path) {}

  const JsonValue& get(const std::string& key, JsonValue::Kind kind, const char* kind_name) const {
    const auto it = obj_.find(key);
    if (it == obj_.end()) fail("lacks the key \"" + key + "\"");
    if (it->second.kind != kind) fail("key \"" + key + "\" must be a " + kind_name);
    return it->second;
  }
  int positive_int(const std::string& key) const {
    const double v = get(key, JsonValue::kNumber, "number").number;
    if (!(v >= 1.0) || v > 1e9 || std::floor(v) != v) fail("key \"" + key + "\" must be a positive integer");
    return static_cast<int>(v);
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError("model file " + path_ + ": " + kMetadataFile + " " + what);
  }

 private:
  const JsonObject& obj_;
  const std::string& path_;
};

ModelInfo parse_model_info(const std::string& json, const std::string& path) {
  JsonObject obj;
  try {
    obj = FlatJsonParser(json).parse();
  } catch (const std::runtime_error& e) {
    throw InputError("model file " + path + ": " + kMetadataFile + " is not a flat JSON object (" + e.what() + ")");
  }
  const MetaReader m(obj, path);
  if (m.positive_int("format") != 1) m.fail("has format != 1 (this runtime reads format 1)");
  ModelInfo info;
  info.name = m.get("name", JsonValue::kString, "string").text;
  const double radius = m.get("radius", JsonValue::kNumber, "number").number;
  if (!(radius > 0.0) || !std::isfinite(radius)) m.fail("key \"radius\" must be a positive number (metres)");
  info.spheroid.radius = static_cast<float>(radius);
  info.spheroid.points_per_patch = m.positive_int("points_per_patch");
  VoxelConfig& v = info.spheroid.voxel;
  v.radius = info.spheroid.radius;
  v.n_r = m.positive_int("n_r");
  v.n_theta = m.positive_int("n_theta");
  v.n_phi = m.positive_int("n_phi");
  v.msf = m.get("msf", JsonValue::kBool, "bool").boolean;
  if (v.msf && v.n_r % 3 != 0) m.fail("has msf true but n_r not divisible by 3");
  if (static_cast<long long>(v.n_r) * v.n_theta * v.n_phi > (1LL << 24)) m.fail("has an implausibly large grid");
  info.descriptor_dim = m.positive_int("descriptor_dim");
  return info;
}

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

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

}  // namespace

struct ScnnModel::Impl {
  torch::jit::script::Module module;
  std::vector<int64_t> patch_shape;  // C, N_r', N_theta, N_phi
  int grid_size = 0;
  int threads = 1;
  bool bf16 = false;
  mutable std::mutex mutex;  // describe() calls are serialised: one forward at a time

  // Runs the network on `b` patches; returns a contiguous float32 [b][D] tensor.
  torch::Tensor forward(const float* grids, int64_t b) const {
    std::vector<int64_t> shape{b};
    shape.insert(shape.end(), patch_shape.begin(), patch_shape.end());
    // from_blob does not copy; the network never writes to its input (in-place ReLUs act on conv outputs).
    torch::Tensor x = torch::from_blob(const_cast<float*>(grids), shape, torch::kFloat32);
    if (bf16) x = x.to(torch::kBFloat16);
    std::vector<torch::jit::IValue> inputs{x};
    torch::Tensor y = const_cast<torch::jit::script::Module&>(module).forward(inputs).toTensor();
    return y.to(torch::kFloat32).contiguous();
  }
};

ScnnModel::ScnnModel(const std::string& path, InferenceConfig config)
    : path_(path), config_(config), impl_(std::make_unique<Impl>()) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError("model file not found: " + path);
  if (!fs::is_regular_file(path, ec)) throw InputError("model path is not a regular file: " + path);
  if (config_.batch_size <= 0) throw InputError("InferenceConfig.batch_size must be positive");

  impl_->threads = resolve_threads(config_.num_threads);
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
  if (impl_->bf16) impl_->module.to(torch::kBFloat16);
  // Freezing inlines the weights and folds eval-mode BatchNorm into the convolutions (fewer passes over
  // the activations; results agree to ~1e-7). A module that cannot be frozen runs as it is.
  try {
    impl_->module = torch::jit::freeze(impl_->module);
  } catch (const std::exception&) {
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
    msg << "model file " << path << ": forward on a 1 x " << v.channels() << " x " << v.radial_bins_out()
        << " x " << v.n_theta << " x " << v.n_phi << " grid (from " << kMetadataFile << ") failed: " << what;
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

bool cpu_has_fast_bf16() {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has = __builtin_cpu_supports("avx512bf16") || __builtin_cpu_supports("amx-bf16");
  return has;
#else
  return false;
#endif
}

std::string default_model_path() {
  namespace fs = std::filesystem;
  std::error_code ec;
  std::vector<fs::path> dirs;
  // An installed copy is relocatable: look beside the library itself first (<prefix>/lib -> <prefix>/share).
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&default_model_path), &info) != 0 && info.dli_fname != nullptr)
    dirs.push_back(fs::path(info.dli_fname).parent_path().parent_path() / "share" / "spherenet" / "models");
  dirs.emplace_back(SPHERENET_DEFAULT_MODEL_DIR);
  dirs.emplace_back(SPHERENET_SOURCE_MODEL_DIR);
  for (const fs::path& dir : dirs) {
    const fs::path p = dir / "spherenet_default.pt";
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

}  // namespace spherenet
