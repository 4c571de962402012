// SPDX-License-Identifier: BSD-3-Clause
#include "features/native_network.hpp"

#include <spherenet/features/scnn_model.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>

namespace spherenet {
namespace {

constexpr char kMagic[] = "SPHNATV1";
constexpr std::size_t kMagicSize = 8;
constexpr int kLayerHeaderInts = 16;
// Every count, size, kernel, stride, dilation and padding of a record: products of two stay within int, and
// a layer's weights are bounded by reals() against the record's own size.
constexpr int kMaxExtent = 1 << 12;

[[noreturn]] void record_error(const std::string& path, const std::string& why) {
  throw InputError("model file " + path + ": its native form (" + kNativeRecordFile + ") " + why);
}

// Sequential little-endian reads of the record, each checked against its end.
class RecordReader {
 public:
  RecordReader(const std::string& record, const std::string& path) : data_(record), path_(path) {}
  std::int32_t int32() {
    std::int32_t v = 0;
    copy(&v, sizeof v);
    return v;
  }
  float real() {
    float v = 0.f;
    copy(&v, sizeof v);
    return v;
  }
  std::vector<float> reals(std::size_t n) {
    if (n > (data_.size() - at_) / sizeof(float)) fail("ends inside a weight array");
    std::vector<float> v(n);
    copy(v.data(), n * sizeof(float));
    return v;
  }
  void skip(std::size_t n) {
    if (n > data_.size() - at_) fail("is truncated");
    at_ += n;
  }
  bool done() const { return at_ == data_.size(); }
  [[noreturn]] void fail(const std::string& why) const { record_error(path_, why); }

 private:
  void copy(void* out, std::size_t n) {
    if (n > data_.size() - at_) fail("is truncated");
    std::memcpy(out, data_.data() + at_, n);  // the record is little-endian, as every CPU we build for
    at_ += n;
  }
  const std::string& data_;
  const std::string& path_;
  std::size_t at_ = 0;
};

int checked(RecordReader& in, int lo, const char* what) {
  const std::int32_t v = in.int32();
  if (v < lo || v > kMaxExtent) in.fail(std::string("has an invalid ") + what + " (" + std::to_string(v) + ")");
  return v;
}

// [cout][kr][kt][kp][cin] -> [kr][kt][kp][cin][cout]: one tap's weights for all output channels contiguous.
std::vector<float> pack_weights(const std::vector<float>& w, int cout, int taps, int cin) {
  std::vector<float> packed(w.size());
  for (int co = 0; co < cout; ++co)
    for (int t = 0; t < taps; ++t)
      for (int ci = 0; ci < cin; ++ci)
        packed[(static_cast<std::size_t>(t) * cin + ci) * cout + co] =
            w[(static_cast<std::size_t>(co) * taps + t) * cin + ci];
  return packed;
}

void l2_normalise(float* v, int n) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += static_cast<double>(v[i]) * v[i];
  const double norm = std::sqrt(sum);
  if (norm > 0.0)  // a dead network's all-zero row stays zero rather than NaN
    for (int i = 0; i < n; ++i) v[i] = static_cast<float>(v[i] / norm);
}

}  // namespace

struct NativeNetwork::Scratch {
  std::vector<float> a, b, input, winograd;
};

NativeNetwork::NativeNetwork(const std::string& record, const std::string& path, const ModelInfo& info) {
  read_layers(record, path);
  const VoxelConfig& v = info.spheroid.voxel;
  if (channels_ != v.channels() || radial_ != v.radial_bins_out() || theta_ != v.n_theta || phi_ != v.n_phi)
    record_error(path, "takes another grid than the metadata's (" + std::to_string(channels_) + " x " +
                           std::to_string(radial_) + " x " + std::to_string(theta_) + " x " + std::to_string(phi_) +
                           ")");
  if (layers_.back().shape.cout != info.descriptor_dim)
    record_error(path, "gives " + std::to_string(layers_.back().shape.cout) + "-d descriptors but the metadata says " +
                           "descriptor_dim " + std::to_string(info.descriptor_dim));
}

void NativeNetwork::read_layers(const std::string& record, const std::string& path) {
  RecordReader in(record, path);
  if (record.compare(0, kMagicSize, kMagic) != 0) in.fail("does not start with " + std::string(kMagic));
  in.skip(kMagicSize);
  if (in.int32() != 1) in.fail("has a version this runtime does not read");
  const int count = checked(in, 1, "layer count");
  channels_ = checked(in, 1, "input channel count");
  radial_ = checked(in, 1, "radial size");
  theta_ = checked(in, 1, "theta size");
  phi_ = checked(in, 1, "phi size");
  norm_ = checked(in, 0, "input normalisation");
  scale_ = in.real();
  if (norm_ > 2 || !(std::isfinite(scale_) && scale_ > 0.f)) in.fail("has an invalid input normalisation");
  int c = channels_, r = radial_, t = theta_, p = phi_;
  largest_ = static_cast<std::size_t>(c) * r * t * p;
  for (int i = 0; i < count; ++i) {
    Layer l;
    native::ConvShape& s = l.shape;
    s.cin = checked(in, 1, "input width");
    s.cout = checked(in, 1, "output width");
    s.kr = checked(in, 1, "kernel"), s.kt = checked(in, 1, "kernel"), s.kp = checked(in, 1, "kernel");
    s.sr = checked(in, 1, "stride"), s.st = checked(in, 1, "stride");
    s.dt = checked(in, 1, "dilation"), s.dp = checked(in, 1, "dilation");
    l.pad_theta_lo = checked(in, 0, "padding"), l.pad_theta_hi = checked(in, 0, "padding");
    l.pad_phi_lo = checked(in, 0, "padding"), l.pad_phi_hi = checked(in, 0, "padding");
    s.relu = checked(in, 0, "activation flag") != 0;
    in.skip(2 * sizeof(std::int32_t));
    l.theta_in = t, l.phi_in = p;
    s.theta_size = t + l.pad_theta_lo + l.pad_theta_hi;
    s.theta_lo = l.pad_theta_lo, s.theta_hi = l.pad_theta_lo + t;
    s.phi_lo = l.pad_phi_lo, s.phi_in = p;
    s.phi_size = p + l.pad_phi_lo + l.pad_phi_hi;
    s.r_out = r >= s.kr ? (r - s.kr) / s.sr + 1 : 0;
    const int theta_span = s.dt * (s.kt - 1) + 1, phi_span = s.dp * (s.kp - 1) + 1;
    s.theta_out = s.theta_size >= theta_span ? (s.theta_size - theta_span) / s.st + 1 : 0;
    s.phi_out = s.phi_size - phi_span + 1;
    if (s.cin != c || s.r_out < 1 || s.theta_out < 1 || s.phi_out < 1 || l.pad_phi_lo > p || l.pad_phi_hi > p)
      in.fail("has layer " + std::to_string(i + 1) + " that does not fit its input");
    const std::size_t taps =
        static_cast<std::size_t>(s.kr) * static_cast<std::size_t>(s.kt) * static_cast<std::size_t>(s.kp);
    if (taps > static_cast<std::size_t>(kMaxExtent)) in.fail("has an implausibly large kernel");
    l.weights = pack_weights(in.reals(static_cast<std::size_t>(s.cout) * taps * static_cast<std::size_t>(s.cin)),
                             s.cout, static_cast<int>(taps), s.cin);
    l.bias = in.reals(static_cast<std::size_t>(s.cout));
    l.vectorised = s.cout % 8 == 0 && native::has_avx2_fma();
    s.avx512 = l.vectorised && native::has_avx512f();
    if (l.vectorised && native::winograd_fits(s)) {
      l.winograd.resize(native::winograd_weight_size(s));
      native::winograd_weights(s, l.weights.data(), l.winograd.data());
      winograd_scratch_ = std::max(winograd_scratch_, native::winograd_scratch_size(s));
    }
    largest_ = std::max(largest_, static_cast<std::size_t>(r) * s.theta_size * s.phi_size * s.cin);
    c = s.cout, r = s.r_out, t = s.theta_out, p = s.phi_out;
    largest_ = std::max(largest_, static_cast<std::size_t>(c) * r * t * p);
    layers_.push_back(std::move(l));
  }
  if (!in.done()) in.fail("has bytes after its last layer");
}

const char* NativeNetwork::kernels() const {
  const auto wide = [](const Layer& l) { return native::avx512_rows(l.shape); };
  if (std::any_of(layers_.begin(), layers_.end(), wide)) return "avx512-fma";
  return native::has_avx2_fma() ? "avx2-fma" : "portable";
}

namespace {

// [r][theta][phi][c] -> the layer's padded input: phi wrapped around by lo / hi cells, theta zero rows.
void pad_input(const float* x, int r, int t, int p, int c, int t_lo, int t_hi, int p_lo, int p_hi, float* out) {
  const std::size_t cell = static_cast<std::size_t>(c);
  const std::size_t row_out = static_cast<std::size_t>(p + p_lo + p_hi) * cell;
  for (int ri = 0; ri < r; ++ri)
    for (int ti = -t_lo; ti < t + t_hi; ++ti, out += row_out) {
      if (ti < 0 || ti >= t) {
        std::fill(out, out + row_out, 0.f);
        continue;
      }
      const float* row = x + (static_cast<std::size_t>(ri) * t + ti) * p * cell;
      std::memcpy(out, row + (p - p_lo) * cell, p_lo * cell * sizeof(float));
      std::memcpy(out + p_lo * cell, row, p * cell * sizeof(float));
      std::memcpy(out + (p_lo + p) * cell, row, p_hi * cell * sizeof(float));
    }
}

}  // namespace

// One patch: the normalised input in channels-last order, then every layer, then max and L2.
void NativeNetwork::forward(const float* grid, Scratch& s, float* descriptor) const {
  const std::size_t cells = static_cast<std::size_t>(radial_) * theta_ * phi_;
  const std::size_t n = cells * channels_;
  float* normalised = channels_ == 1 ? s.a.data() : s.input.data();
  if (norm_ == 2 && native::has_avx2_fma())
    native::log1p_scaled_avx2(grid, normalised, n, scale_);
  else if (norm_ == 2)
    native::log1p_scaled_portable(grid, normalised, n, scale_);
  else
    for (std::size_t i = 0; i < n; ++i) normalised[i] = norm_ == 1 ? grid[i] * scale_ : grid[i];
  if (channels_ > 1)  // [c][cells] -> [cells][c]
    for (std::size_t i = 0; i < cells; ++i)
      for (int c = 0; c < channels_; ++c) s.a[i * channels_ + c] = normalised[c * cells + i];
  // Each layer reads `x` and leaves its output in `x`; a Winograd layer reads it unpadded into the other
  // buffer, a direct one pads it into the other buffer and writes back.
  float *x = s.a.data(), *other = s.b.data();
  int r = radial_;
  for (const Layer& l : layers_) {
    const native::ConvShape& sh = l.shape;
    if (!l.winograd.empty()) {
      native::conv_winograd_avx2(sh, x, l.winograd.data(), l.bias.data(), other, s.winograd.data());
      std::swap(x, other);
    } else {
      pad_input(x, r, l.theta_in, l.phi_in, sh.cin, l.pad_theta_lo, l.pad_theta_hi, l.pad_phi_lo, l.pad_phi_hi, other);
      (l.vectorised ? native::conv_avx2 : native::conv_portable)(sh, other, l.weights.data(), l.bias.data(), x);
    }
    r = sh.r_out;
  }
  const native::ConvShape& last = layers_.back().shape;
  const std::size_t out_cells = static_cast<std::size_t>(last.r_out) * last.theta_out * last.phi_out;
  const int dim = last.cout;
  std::copy(x, x + dim, descriptor);
  for (std::size_t i = 1; i < out_cells; ++i)
    for (int c = 0; c < dim; ++c) descriptor[c] = std::max(descriptor[c], x[i * dim + c]);
  l2_normalise(descriptor, dim);
}

DescriptorMatrix NativeNetwork::describe(const float* grids, int num_patches, int threads) const {
  const int dim = layers_.back().shape.cout;
  DescriptorMatrix out(num_patches, dim);
  const std::size_t grid_size = static_cast<std::size_t>(channels_) * radial_ * theta_ * phi_;
#pragma omp parallel num_threads(threads)
  {
    Scratch scratch{std::vector<float>(largest_), std::vector<float>(largest_),
                    std::vector<float>(channels_ > 1 ? grid_size : 0), std::vector<float>(winograd_scratch_)};
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < num_patches; ++i)
      forward(grids + static_cast<std::size_t>(i) * grid_size, scratch, out.row(i).data());
  }
  return out;
}

}  // namespace spherenet
