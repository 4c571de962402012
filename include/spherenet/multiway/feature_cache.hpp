// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Describe results kept on disk, so that a re-run, or a run with one more scan, describes only what is new.
// One file per scan, named by a key that hashes the file's content and every setting the descriptors depend
// on: another cloud or another setting is another file. A file that does not read back exactly (truncated,
// another key inside, bad sizes) is ignored, and the scan described again.
#include <spherenet/features/describer.hpp>
#include <spherenet/registration/registrar.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace spherenet {

/// What a scan's cached description is made of: its features and the offset they are relative to.
struct ScanFeatures {
  Features features;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< original point = offset + keypoint
};

/// 64-bit FNV-1a of `size` bytes, continuing from `h` (FNV's start value by default): the cache keys' hash.
std::uint64_t fnv1a_64(const void* data, std::size_t size, std::uint64_t h = 1469598103934665603ULL);

/// 64-bit FNV-1a of the bytes of a file (InputError if it cannot be read).
std::uint64_t file_content_hash(const std::string& path);

/// The settings describe() depends on, as text (descriptor, model, R, voxels, keypoints, seed, ...).
std::string describe_settings_text(const RegistrarConfig& config);

/// `features` as bytes under `key` (the cache file's content), and back: nothing unless `bytes` is exactly
/// such a record of `key` (checksum, sizes and key checked). Also what MPI ranks exchange.
std::string encode_scan_features(const std::string& key, const ScanFeatures& features);
std::optional<ScanFeatures> decode_scan_features(const std::string& bytes, const std::string& key);

class FeatureCache {
 public:
  explicit FeatureCache(std::string dir);  ///< creates `dir` (InputError if it cannot)
  /// The key of a cloud (its content hash) under the describe settings.
  static std::string key(std::uint64_t content_hash, const RegistrarConfig& config);
  /// The cached features of `key`; nothing when absent or unreadable.
  std::optional<ScanFeatures> load(const std::string& key) const;
  /// Stores `features` under `key` (written to a temporary and renamed: readers never see half a file).
  void store(const std::string& key, const ScanFeatures& features) const;
  std::string path_of(const std::string& key) const;

 private:
  std::string dir_;
};

}  // namespace spherenet
