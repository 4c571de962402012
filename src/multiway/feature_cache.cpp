// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/feature_cache.hpp>
#include <spherenet/types.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <system_error>

#include <unistd.h>

namespace spherenet {
namespace {

constexpr char kMagic[8] = {'S', 'N', 'F', 'C', 'A', 'C', 'H', '2'};

// The model file's identity without reading it: path, size and modification time.
std::string model_identity(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  const auto time = std::filesystem::last_write_time(path, ec);
  return path + ":" + std::to_string(ec ? 0 : size) + ":" + std::to_string(ec ? 0 : time.time_since_epoch().count());
}

template <typename T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
void put_floats(std::string& out, const float* data, std::size_t count) {
  out.append(reinterpret_cast<const char*>(data), count * sizeof(float));
}

// Reads from a byte buffer; every read checks the bytes left, so a short file fails instead of overrunning.
class Reader {
 public:
  explicit Reader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  bool get(T& v) {
    return get_bytes(&v, sizeof(T));
  }
  bool get_bytes(void* out, std::size_t size) {
    if (size > bytes_.size() - at_) return false;
    std::copy_n(bytes_.data() + at_, size, static_cast<char*>(out));
    at_ += size;
    return true;
  }
  bool at_end() const { return at_ == bytes_.size(); }
  std::size_t left() const { return bytes_.size() - at_; }

 private:
  const std::string& bytes_;
  std::size_t at_ = 0;
};

bool get_points(Reader& in, Points& points) {
  std::uint64_t n = 0;
  if (!in.get(n) || n > in.left() / (3 * sizeof(float))) return false;
  points.resize(n);
  for (auto& p : points)
    if (!in.get_bytes(p.data(), 3 * sizeof(float))) return false;
  return true;
}

void put_points(std::string& out, const Points& points) {
  put(out, static_cast<std::uint64_t>(points.size()));
  for (const auto& p : points) put_floats(out, p.data(), 3);
}

std::string encode_record(const std::string& key, const ScanFeatures& s) {
  std::string out(kMagic, sizeof(kMagic));
  put(out, static_cast<std::uint64_t>(key.size()));
  out += key;
  for (int k = 0; k < 3; ++k) put(out, s.offset[k]);
  put_floats(out, s.features.viewpoint.data(), 3);
  put_points(out, s.features.keypoints);
  put(out, static_cast<std::uint64_t>(s.features.descriptors.rows()));
  put(out, static_cast<std::uint64_t>(s.features.descriptors.cols()));
  put_floats(out, s.features.descriptors.data(), static_cast<std::size_t>(s.features.descriptors.size()));
  put_points(out, s.features.surface);
  put_points(out, s.features.evidence_surface);
  put(out, fnv1a_64(out.data(), out.size()));  // a checksum of everything before it
  return out;
}

bool decode_record(const std::string& bytes, const std::string& key, ScanFeatures& s) {
  if (bytes.size() < sizeof(kMagic) + 8 || bytes.compare(0, sizeof(kMagic), kMagic, sizeof(kMagic)) != 0) return false;
  std::uint64_t checksum = 0;
  std::copy_n(bytes.data() + bytes.size() - 8, 8, reinterpret_cast<char*>(&checksum));
  if (checksum != fnv1a_64(bytes.data(), bytes.size() - 8)) return false;
  const std::string body = bytes.substr(sizeof(kMagic), bytes.size() - sizeof(kMagic) - 8);
  Reader in(body);
  std::uint64_t key_size = 0, rows = 0, cols = 0;
  if (!in.get(key_size) || key_size != key.size()) return false;
  std::string stored(key_size, '\0');
  if (!in.get_bytes(stored.data(), key_size) || stored != key) return false;
  for (int k = 0; k < 3; ++k)
    if (!in.get(s.offset[k])) return false;
  if (!in.get_bytes(s.features.viewpoint.data(), 3 * sizeof(float)) || !get_points(in, s.features.keypoints))
    return false;
  if (!in.get(rows) || !in.get(cols) || rows != s.features.keypoints.size() || cols > 100000 ||
      (cols > 0 && rows > in.left() / (cols * sizeof(float))))
    return false;
  s.features.descriptors.resize(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  if (!in.get_bytes(s.features.descriptors.data(), rows * cols * sizeof(float))) return false;
  return get_points(in, s.features.surface) && get_points(in, s.features.evidence_surface) && in.at_end();
}

}  // namespace

std::uint64_t fnv1a_64(const void* data, std::size_t size, std::uint64_t h) {
  const auto* bytes = static_cast<const unsigned char*>(data);
  for (std::size_t k = 0; k < size; ++k) h = (h ^ bytes[k]) * 1099511628211ULL;
  return h;
}

std::string encode_scan_features(const std::string& key, const ScanFeatures& features) {
  return encode_record(key, features);
}

std::optional<ScanFeatures> decode_scan_features(const std::string& bytes, const std::string& key) {
  ScanFeatures s;
  if (!decode_record(bytes, key, s)) return std::nullopt;
  return s;
}

std::uint64_t file_content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read");
  std::uint64_t h = fnv1a_64(nullptr, 0);
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    h = fnv1a_64(buffer.data(), static_cast<std::size_t>(in.gcount()), h);
  }
  return h;
}

std::string describe_settings_text(const RegistrarConfig& c) {
  std::ostringstream os;
  os.precision(9);
  os << "descriptor=" << to_string(c.descriptor) << " keypoints=" << c.num_keypoints << " seed=" << c.seed;
  if (c.descriptor == DescriptorKind::Scnn)
    os << " model=" << model_identity(c.model_path) << " radius=" << c.radius << " kp_voxel=" << c.keypoint_voxel_size
       << " kp_min=" << c.keypoint_voxel_min_points << " front_end=" << static_cast<int>(c.front_end)
       << " bf16=" << c.inference.bf16 << " native_norm=" << c.inference.native_input_norm;
  else
    os << " fpfh_voxel=" << c.fpfh.voxel_size << " fpfh_min=" << c.fpfh.surface_min_points
       << " normal=" << c.fpfh.normal_radius_factor << " feature=" << c.fpfh.feature_radius_factor;
  // The surfaces are stored with the features: the verify stage's where it runs, and the verdict's.
  os << " verify=" << c.verify.top_k << " verify_voxel=" << c.verify.voxel_ratio * c.ransac.inlier_threshold
     << " evidence_voxel=" << c.trust.inlier_distance;
  return os.str();
}

FeatureCache::FeatureCache(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec || !std::filesystem::is_directory(dir_)) throw InputError("--cache " + dir_ + ": cannot create the folder");
}

std::string FeatureCache::key(std::uint64_t content_hash, const RegistrarConfig& config) {
  const std::string settings = describe_settings_text(config);
  char text[40];
  std::snprintf(text, sizeof(text), "%016llx-%016llx", static_cast<unsigned long long>(content_hash),
                static_cast<unsigned long long>(fnv1a_64(settings.data(), settings.size())));
  return text;
}

std::string FeatureCache::path_of(const std::string& key) const { return dir_ + "/" + key + ".features"; }

std::optional<ScanFeatures> FeatureCache::load(const std::string& key) const {
  std::ifstream in(path_of(key), std::ios::binary);
  if (!in) return std::nullopt;
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return decode_scan_features(bytes, key);
}

void FeatureCache::store(const std::string& key, const ScanFeatures& features) const {
  const std::string target = path_of(key);
  // A name per process: ranks of one MPI run may store the same scan at once.
  const std::string temporary = target + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    const std::string bytes = encode_record(key, features);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw InputError("--cache: cannot write " + temporary);
  }
  std::error_code ec;
  std::filesystem::rename(temporary, target, ec);
  if (ec) throw InputError("--cache: cannot rename " + temporary + " to " + target);
}

}  // namespace spherenet
