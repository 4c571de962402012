#pragma once
// The pipeline: a thin object over the modules, configured by one plain struct.
//   cloud -> [voxel grid] -> keypoints -> descriptors (SCNN: patches/LRF/spherical voxels/TorchScript;
//   FPFH: PCL) -> mutual matching -> correspondence RANSAC -> [ICP] -> RegistrationResult
#include <spherenet/features/fpfh.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/registration/icp.hpp>
#include <spherenet/registration/matcher.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spherenet {

enum class DescriptorKind { Scnn, Fpfh };
DescriptorKind parse_descriptor_kind(const std::string& name);  ///< "scnn" | "fpfh"; InputError otherwise
std::string to_string(DescriptorKind kind);

/// The documented "trusted" rule: converged, at least `min_inliers` RANSAC inliers, and at least
/// `min_inlier_ratio` of the correspondences are inliers. Calibrated on held-out synthetic pairs
/// (spherenet_synth seed 999, 80 pairs per method): no wrong result was trusted there (README).
struct TrustRule {
  int min_inliers = 30;
  double min_inlier_ratio = 0.05;
};

struct RegistrarConfig {
  DescriptorKind descriptor = DescriptorKind::Scnn;
  std::string model_path;         ///< SCNN model; empty: the bundled default model
  float voxel_size = 0.f;         ///< SCNN: optional downsampling before keypoint sampling (0 = off);
                                  ///< patches always come from the full-resolution cloud
  int num_keypoints = 5000;       ///< random keypoints per cloud (all points if fewer)
  std::uint64_t seed = 42;        ///< keypoints, patch sampling and RANSAC all derive from it
  int num_threads = 0;            ///< OpenMP and libtorch threads; <= 0: all cores
  FpfhConfig fpfh;                ///< FPFH mode: keypoints are drawn from the fpfh.voxel_size cloud
  InferenceConfig inference;      ///< batch size, bf16 (threads come from num_threads)
  MatcherConfig matcher;
  RansacConfig ransac;            ///< ransac.seed is derived from `seed`
  bool icp = false;               ///< point-to-plane ICP refinement after RANSAC
  IcpConfig icp_config;
  TrustRule trust;
};

/// Seconds spent per stage, in pipeline order.
using StageTimes = std::vector<std::pair<std::string, double>>;

/// Keypoints and their descriptors for one cloud; reusable across many registrations.
struct Features {
  Points keypoints;
  DescriptorMatrix descriptors;  ///< one L2-normalised row per keypoint
  StageTimes times;
};

struct RegistrationResult {
  bool converged = false;          ///< RANSAC found a model; if false, T_target_source is not a result
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();  ///< maps source points into the target frame
  int num_source_keypoints = 0;
  int num_target_keypoints = 0;
  int num_correspondences = 0;
  int num_inliers = 0;
  double inlier_ratio = 0.0;       ///< num_inliers / num_correspondences
  bool trusted = false;            ///< TrustRule verdict
  bool icp_refined = false;
  Correspondences correspondences; ///< mutual matches (source/target keypoint indices)
  std::vector<int> inliers;        ///< indices into `correspondences`
  StageTimes times;
};

class Registrar {
 public:
  /// Loads the model once (SCNN mode); throws InputError for a bad model file or config.
  explicit Registrar(RegistrarConfig config = {});
  ~Registrar();
  Registrar(const Registrar&) = delete;
  Registrar& operator=(const Registrar&) = delete;

  const RegistrarConfig& config() const { return config_; }
  /// The loaded model (nullptr in FPFH mode).
  const ScnnModel* model() const { return model_.get(); }

  /// (a) keypoints + descriptors of one cloud. `stream` separates the random streams of different
  /// clouds under one seed (e.g. 0 for source, 1 for target). Throws InputError for too few points.
  Features describe(const Points& cloud, std::uint64_t stream = 0) const;

  /// (a') descriptors at given keypoints (e.g. a benchmark's official keypoint files), with the same
  /// descriptor settings and seeding as describe().
  Features describe_at(const Points& cloud, Points keypoints, std::uint64_t stream = 0) const;

  /// (b) registration of two precomputed feature sets.
  RegistrationResult align(const Features& source, const Features& target) const;

  /// Registration of two clouds: describe both, then align; ICP (if on) runs on the full clouds.
  RegistrationResult align(const Points& source, const Points& target) const;

  // All const members are safe to call concurrently from several threads (network calls are
  // serialised inside ScnnModel; everything else is stateless).

 private:
  /// Fills f.descriptors for f.keypoints; `fpfh_surface` is the downsampled cloud in FPFH mode.
  void compute_descriptors(const Points& cloud, const Points& fpfh_surface, std::uint64_t seed, Features& f) const;

  RegistrarConfig config_;
  std::unique_ptr<ScnnModel> model_;
};

}  // namespace spherenet
