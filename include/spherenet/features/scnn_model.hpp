// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A TorchScript spherical CNN loaded with libtorch (CPU). The model file carries its own voxel
// configuration as an extra file "spherenet.json" inside the TorchScript archive, e.g.
//   {"format": 1, "name": "scnn-tiny", "radius": 0.3, "n_r": 15, "n_theta": 20, "n_phi": 40,
//    "msf": false, "points_per_patch": 2048, "descriptor_dim": 32}
// Input: float32 [B][C][N_r'][N_theta][N_phi] (see spherical_voxelizer.hpp); output [B][descriptor_dim].
#include <spherenet/types.hpp>
#include <spherenet/features/spheroid_generator.hpp>

#include <memory>
#include <string>
#include <vector>

namespace spherenet {

struct ModelInfo {
  std::string name;
  SpheroidConfig spheroid;  ///< radius, points per patch, bins, MSF
  int descriptor_dim = 0;
  double flops_per_patch = 0.0;  ///< optional metadata key: network cost per patch (0 when absent)
  /// Optional: "flat2d-cl" for files in the Conv2d-only inference form (training/inference_form.py, ~2x
  /// faster on CPUs with bf16 matrix units); empty for a training-form file (re-export it with
  /// training/export_model.py --from-model). inference_flops_per_patch: that form's dense work.
  std::string inference_form;
  double inference_flops_per_patch = 0.0;
};

/// Who runs the network. Native: spherenet's own fp32 kernels (AVX2 + FMA, and AVX-512 where the CPU has them) on the
/// model file's native form, no libtorch loaded; Libtorch: the TorchScript graph (fp32 or bf16); Auto:
/// native unless bf16 is asked for or the file has no native form.
enum class NetworkEngine { Auto, Native, Libtorch };
NetworkEngine parse_network_engine(const std::string& name);  ///< "auto" | "native" | "libtorch"; InputError otherwise
std::string to_string(NetworkEngine engine);

struct InferenceConfig {
  int batch_size = 256;  ///< libtorch: patches per forward call
  /// Network in bfloat16 through libtorch; output stays float32. Off by default on every CPU: the native fp32
  /// engine loads no libtorch, is exact, and was faster than libtorch's bf16 wherever both were timed
  /// (docs/results/speed.md).
  bool bf16 = false;
  NetworkEngine engine = NetworkEngine::Auto;
  /// bf16 only: the model file's input normalisation (log1p(x * scale)) computed here in one pass, with the
  /// same bf16 roundings as the file's own ops, instead of by libtorch's cast + multiply + log1p passes.
  bool native_input_norm = true;
};

class ScnnModel {
 public:
  /// Loads and validates; throws InputError naming the file for a missing, corrupt or non-spherenet
  /// file, missing/invalid metadata, or a model whose output does not match descriptor_dim.
  /// `num_threads`: the network's threads, <= 0: all (resolve_threads). The engine follows
  /// config.engine. libtorch lives in the plugin libspherenet_scnn.so beside libspherenet
  /// ($SPHERENET_SCNN_PLUGIN: another path), opened only when a model runs on it; where it is missing
  /// (or the build has no libtorch) such a model throws InputError.
  explicit ScnnModel(const std::string& path, InferenceConfig config = {}, int num_threads = 0);
  ~ScnnModel();
  ScnnModel(const ScnnModel&) = delete;
  ScnnModel& operator=(const ScnnModel&) = delete;

  const ModelInfo& info() const { return info_; }
  const std::string& path() const { return path_; }
  /// What runs the network: "native avx2-fma", "native portable", "libtorch fp32" or "libtorch bf16".
  std::string engine() const;
  /// True when this model's input normalisation runs natively (InferenceConfig::native_input_norm, bf16,
  /// and a file whose network sits in the InputNorm wrapper that training/train.py exports).
  bool native_input_norm() const;

  /// Descriptors for `num_patches` grids laid out back to back (num_patches x grid_size floats), in
  /// batches of config.batch_size; rows are L2-normalised. Thread-safe (calls are serialised).
  DescriptorMatrix describe(const float* grids, int num_patches) const;

 private:
  struct Impl;
  std::string path_;
  ModelInfo info_;
  InferenceConfig config_;
  std::unique_ptr<Impl> impl_;
};

/// The extra file of a model archive that holds its metadata (flat JSON, see above).
inline constexpr const char* kModelMetadataFile = "spherenet.json";

/// Validates the metadata JSON of model file `path` (named in errors); InputError for anything wrong.
ModelInfo parse_model_info(const std::string& json, const std::string& path);

/// The metadata of model file `path` without loading the network (reads only the archive's metadata
/// record, without libtorch: milliseconds). Same errors as ScnnModel's constructor for a missing,
/// unreadable or metadata-less file.
ModelInfo read_model_info(const std::string& path);

/// Whether model file `path` carries a native form (the native engine can run it); InputError as read_model_info.
bool model_has_native_form(const std::string& path);

/// The bundled models: the default (indoor scans, R = 0.30 m; also used for objects) and the outdoor model
/// (street LiDAR, R = 2.0 m). models/README.md has their cards.
inline constexpr const char* kDefaultModelFile = "spherenet_default.pt";
inline constexpr const char* kOutdoorModelFile = "spherenet_outdoor.pt";

/// Bundled model `file` looked up in $SPHERENET_MODEL_DIR, then as models/<file> by find_data_file()
/// (beside the library; no compiled-in path); empty string if none is present.
std::string bundled_model_path(const std::string& file);

/// The bundled default model (kDefaultModelFile); empty string if absent.
std::string default_model_path();

/// Paths of the bundled models present, the default first (for choosing one by scale).
std::vector<std::string> bundled_model_paths();

}  // namespace spherenet
