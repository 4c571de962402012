// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Pairwise results kept on disk beside the feature cache, so that a re-run, or a run with one more scan,
// registers only the pairs it has not seen. A pair's file is named by the identities of its two scans'
// features and a text naming every setting the pairwise result depends on; its content is the edge file
// of scene_io.hpp (exact numbers), checked against both on reading. An unreadable file is ignored.
#include <spherenet/multiway/feature_cache.hpp>
#include <spherenet/multiway/pose_graph.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace spherenet {

/// 64-bit FNV-1a of a scan's features (keypoints, descriptors, surface, viewpoint, offset).
std::uint64_t features_identity(const ScanFeatures& features);

class PairCache {
 public:
  /// `dir`/pairs holds the files; `settings` names the pairwise settings (MultiwayConfig::pair_settings).
  PairCache(const std::string& dir, std::string settings);
  /// The edge of scan j onto scan i (with i and j set to the given indices); nothing when not cached.
  std::optional<GraphEdge> load(int i, int j, const ScanFeatures& scan_i, const ScanFeatures& scan_j) const;
  void store(const GraphEdge& edge, const ScanFeatures& scan_i, const ScanFeatures& scan_j) const;

 private:
  std::string path_of(std::uint64_t id_i, std::uint64_t id_j) const;
  std::string dir_;
  std::string settings_;
};

}  // namespace spherenet
