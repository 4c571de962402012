// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Multiway registration: N scans of one scene in, one pose per scan out.
//   describe each scan once (one Registrar, optionally a disk cache) -> candidate pairs -> pairwise align
//   of the precomputed features -> pose graph over the trusted edges and those cycles confirm (pose_graph.hpp)
//   -> optionally each kept edge refined by ICP on the points and the graph optimised again -> poses per component
// The stages are public so that an app can spread describe and align over processes and join them again.
#include <spherenet/multiway/candidate_pairs.hpp>
#include <spherenet/multiway/feature_cache.hpp>
#include <spherenet/multiway/pair_cache.hpp>
#include <spherenet/multiway/pose_graph.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/setup.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spherenet {

struct MultiwayConfig {
  PairingConfig pairing;
  PoseGraphConfig graph;
  std::string cache_dir;  ///< describe results kept here (feature_cache.hpp); empty: none
  /// With cache_dir: a text naming every setting the pairwise results depend on (spherenet_multiway writes
  /// its resolved pipeline flags); pair results are then cached under it too (pair_cache.hpp). Empty: only
  /// the descriptors are cached, since the library cannot tell which of its settings a caller varies.
  std::string pair_settings;
  /// Re-register the kept edges by ICP on the scans' points from the graph's poses, and optimise again
  /// (edge_refinement.hpp). Off by default: it made the bunny map more accurate, but the 3dmatch-mini
  /// kitchen less and synthetic sequences either way (docs/results/multiway.md).
  bool refine = false;
};

/// One scan: a name for the outputs, its points in double, and the identity of its content for the cache
/// (file_content_hash of its file; 0: a hash of the points).
struct ScanInput {
  std::string name;
  PointsD points;
  std::uint64_t content_hash = 0;
};

/// A scan's place in the scene. Component 0 is the map (the largest component; its frame is its lowest
/// scan's); scans of a smaller component are posed in the frame of that component's lowest scan; a scan no
/// kept edge joins is not registered (component -1, identity pose).
struct ScanPose {
  std::string name;
  bool registered = false;
  int component = -1;
  Eigen::Matrix4d T_map_scan = Eigen::Matrix4d::Identity();
};

struct SceneResult {
  std::vector<ScanPose> scans;
  std::vector<GraphEdge> edges;  ///< one per pair tried, in pair order
  double radius = 0.0;           ///< R (m) of the run
  int optimisations = 0;         ///< pose-graph optimisations (1 + one per dropped edge)
};

/// One line of progress ("[k/N] describe scan ...", "[k/P] pair i-j ..."); empty: silent.
using ProgressFn = std::function<void(const std::string& line)>;

class SceneRegistrar {
 public:
  /// Resolves the pairwise settings as spherenet_register would for the pair (first, second) (prepare_run:
  /// scale, model) and shares them, and one Registrar, for every pair of the scene.
  SceneRegistrar(const RegistrationOptions& options, MultiwayConfig config, const PointsD& first,
                 const PointsD& second);
  /// With the pairwise settings resolved beforehand (prepare_run), e.g. to name them in config.pair_settings.
  SceneRegistrar(RunSetup setup, MultiwayConfig config);
  ~SceneRegistrar();
  SceneRegistrar(const SceneRegistrar&) = delete;
  SceneRegistrar& operator=(const SceneRegistrar&) = delete;

  const RunSetup& setup() const { return setup_; }
  const MultiwayConfig& config() const { return config_; }

  /// Keypoints and descriptors of one scan in its own recentred frame, from the cache when it has them.
  ScanFeatures describe(const ScanInput& scan) const;
  /// Whether the cache holds scan's features (describe() would not compute them).
  bool cached(const ScanInput& scan) const;
  /// The pairs to register (candidate_pairs over the scans' global descriptors).
  std::vector<std::pair<int, int>> pairs(const std::vector<ScanFeatures>& scans) const;
  /// Registers scan j onto scan i: the edge with its verdict and information matrix, from the pair cache when
  /// it has it (`cached` says whether it did).
  GraphEdge align_pair(int i, int j, const ScanFeatures& scan_i, const ScanFeatures& scan_j,
                       bool* cached = nullptr) const;
  /// The pose graph over `edges` (corroboration.hpp), refined on the scans' points with config.refine
  /// (edge_refinement.hpp), and the poses of the scans.
  SceneResult solve(const std::vector<ScanInput>& scans, std::vector<GraphEdge> edges) const;
  /// What solve() does, as a progress line.
  std::string solve_step() const;

  /// All stages in one process.
  SceneResult register_scans(const std::vector<ScanInput>& scans, const ProgressFn& progress = {}) const;

 private:
  std::string cache_key(const ScanInput& scan) const;
  GraphSolution solve_graph(const std::vector<ScanInput>& scans, std::vector<GraphEdge> edges) const;
  GraphEdge register_pair(int i, int j, const ScanFeatures& scan_i, const ScanFeatures& scan_j) const;

  MultiwayConfig config_;
  RunSetup setup_;
  std::unique_ptr<Registrar> registrar_;
  std::unique_ptr<FeatureCache> cache_;
  std::unique_ptr<PairCache> pair_cache_;
};

}  // namespace spherenet
