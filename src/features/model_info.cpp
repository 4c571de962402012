// SPDX-License-Identifier: BSD-3-Clause
// The torch-free half of the SCNN runtime: metadata validation, the default model's location and the
// CPU capability probe (also built without libtorch, so a build without libtorch still reports them).
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/paths.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <vector>

namespace spherenet {
namespace {

constexpr const char* kMetadataFile = kModelMetadataFile;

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

}  // namespace

ModelInfo parse_model_info(const std::string& json, const std::string& path) {
  JsonObject obj;
  try {
    obj = parse_flat_json(json);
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
  if (const auto it = obj.find("flops_per_patch"); it != obj.end() && it->second.kind == JsonValue::kNumber &&
                                                   std::isfinite(it->second.number) && it->second.number > 0.0)
    info.flops_per_patch = it->second.number;  // informational (benchmarks report GFLOP/s); never required
  if (const auto it = obj.find("inference_form"); it != obj.end() && it->second.kind == JsonValue::kString)
    info.inference_form = it->second.text;
  if (const auto it = obj.find("inference_flops_per_patch"); it != obj.end() && it->second.kind == JsonValue::kNumber &&
                                                             std::isfinite(it->second.number) &&
                                                             it->second.number > 0.0)
    info.inference_flops_per_patch = it->second.number;
  return info;
}

std::string bundled_model_path(const std::string& file) {
  // $SPHERENET_MODEL_DIR first (a user's own models), then the data roots of find_data_file().
  if (const char* env = std::getenv("SPHERENET_MODEL_DIR"); env != nullptr && *env != '\0') {
    const std::filesystem::path p = std::filesystem::path(env) / file;
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec)) return p.string();
  }
  return find_data_file("models/" + file);
}

std::string default_model_path() { return bundled_model_path(kDefaultModelFile); }

std::vector<std::string> bundled_model_paths() {
  std::vector<std::string> out;
  for (const char* file : {kDefaultModelFile, kOutdoorModelFile})
    if (std::string path = bundled_model_path(file); !path.empty()) out.push_back(path);
  return out;
}

}  // namespace spherenet
