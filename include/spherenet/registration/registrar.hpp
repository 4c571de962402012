// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The pipeline: a thin object over the modules, configured by one plain struct.
//   cloud -> [voxel grid] -> keypoints -> descriptors (SCNN: patches/LRF/spherical voxels/TorchScript;
//   FPFH: PCL) -> mutual matching (+ top-3 candidates) -> maximal-clique estimator verified by PCL's
//   correspondence model, PCL RANSAC its fallback (or RANSAC / SC2) -> [ICP] -> RegistrationResult
#include <spherenet/features/fpfh.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/registration/compat_estimator.hpp>
#include <spherenet/registration/icp.hpp>
#include <spherenet/registration/mac_estimator.hpp>
#include <spherenet/registration/matcher.hpp>
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/scale.hpp>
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

/// Which estimator turns the correspondences into a transform. Ransac: PCL correspondence RANSAC (+ refit).
/// Sc2: the compatibility-guided SC2-PCR-style estimator (compat_estimator.hpp), falling back to RANSAC
/// when it finds no hypothesis. Both: run both and keep the hypothesis with more inliers at the RANSAC
/// threshold, both counted by PCL's SampleConsensusModelRegistration (ties: RANSAC's). Mac: the maximal-clique
/// estimator (mac_estimator.hpp), RANSAC as its fallback. All: RANSAC, SC2 and MAC, the most inliers by the
/// same count (ties: RANSAC, then SC2).
enum class EstimatorKind { Ransac, Sc2, Both, Mac, All };
/// "ransac" | "sc2" | "both" | "mac" | "all"; InputError otherwise
EstimatorKind parse_estimator_kind(const std::string& name);
std::string to_string(EstimatorKind kind);

/// What the SC2 estimator's graph is built from. Mutual: the mutual nearest neighbours (the registration's
/// correspondences, what RANSAC gets). TopK: match_candidates() (k nearest in both directions), ranked
/// mutual first, then by Lowe's ratio, then distance, capped at CompatConfig::max_candidates; SC2 verifies
/// its hypotheses over the mutual correspondences, as RANSAC's are, so the inliers and Both's comparison
/// speak about the same list.
enum class CompatInput { Mutual, TopK };
CompatInput parse_compat_input(const std::string& name);  ///< "mutual" | "topk"; InputError otherwise
std::string to_string(CompatInput input);

/// The documented "trusted" rule, judged on the final transform and independent of the RANSAC threshold
/// the user chose (a loose threshold makes RANSAC accept anything; it must not make the verdict do so):
/// converged, and among the correspondences within `inlier_distance` of the estimate at least
/// `min_inliers`, at least `min_inlier_ratio` of all correspondences, and spread in all three directions
/// (the smallest principal standard deviation of their target keypoints at least `min_spread`: collinear
/// or coplanar inliers do not fix a rigid motion). Calibrated on held-out synthetic pairs and negative
/// pairs (README, "Trust rule").
struct TrustRule {
  int min_inliers = 30;
  double min_inlier_ratio = 0.05;
  float inlier_distance = 0.05f;  ///< m; the default RANSAC threshold
  float min_spread = 0.1f;        ///< m; 2x inlier_distance
  /// opt-in: where the free-space re-ranking ran, the kept pose may lay at most this share of the keypoints into
  /// space the other sensor saw through (1 = off, the default: right poses of noisy real fragments reach 0.144 and
  /// of a synthetic set 0.150, the wrong trusted ones seen 0.146 and 0.187; README "Trust rule")
  double max_free_space_share = 1.0;
};

struct RegistrarConfig {
  DescriptorKind descriptor = DescriptorKind::Scnn;
  std::string model_path;  ///< SCNN model; empty: the bundled default model
  float radius = 0.f;      ///< support radius R (m) of the SCNN patches: 0 = the model's own (0.30 m for the default
                           ///< model). The distances below are absolute; apply_radius() (scale.hpp) sets them all
                           ///< from one R, choose_radius() picks R from the data.
  /// SCNN: keypoints are sampled on a copy of the cloud downsampled to this voxel (R / 6; 0 = on the full cloud),
  /// so they spread over the surface instead of crowding where the sensor was close; patches always come from the
  /// full cloud. Voxels of stray points are left out (keypoint_voxel_min_points). On synthetic low-overlap sets
  /// this registered more pairs than the full cloud (README "Low overlap").
  float keypoint_voxel_size = 0.05f;
  int keypoint_voxel_min_points = 0;  ///< a voxel of the keypoint copy needs this many points (0: from the cloud's
                                      ///< density, stray_voxel_min_points in voxel_grid.hpp; 1: every voxel)
  int num_keypoints = 5000;           ///< random keypoints per cloud, drawn from the voxel copy (all of it if fewer)
  std::uint64_t seed = 42;            ///< keypoints, patch sampling and RANSAC all derive from it
  int num_threads = 0;                ///< OpenMP and libtorch threads; <= 0: resolve_threads (OMP_NUM_THREADS/all)
  FpfhConfig fpfh;                    ///< FPFH mode: keypoints are drawn from the fpfh.voxel_size cloud
  InferenceConfig inference;          ///< network batch size and precision
  FrontEnd front_end = kDefaultFrontEnd;  ///< SCNN patch front end (spheroid_generator.hpp)
  MatcherConfig matcher;
  RansacConfig ransac;
  /// see EstimatorKind; ransac.inlier_threshold is the verification threshold of every estimator. Default: MAC
  /// verified over the top-3 candidates (RANSAC its fallback): on four synthetic low-overlap sets it registered
  /// 6-26 points more than RANSAC and more real pairs of 3dmatch-mini and the bunny scans, at a fraction of
  /// RANSAC's cost (README "Low overlap", issue 11). apply_scale() sets RANSAC at street scale.
  EstimatorKind estimator = EstimatorKind::Mac;
  CompatConfig compat;            ///< the SC2 estimator's settings
  MacConfig mac;                  ///< the MAC estimator's settings
  int mac_verify_candidates = 3;  ///< > 0: MAC's clique fits are verified (and the winner refit) over the top-k
                                  ///< candidates of both directions (match_candidates; for k <= 3 the same pass
                                  ///< as the mutual matching) instead of the mutual matches; its inliers are then
                                  ///< re-counted over the mutual matches (fewer than 3: no MAC result). 0: the
                                  ///< mutual matches
  CompatInput compat_input = CompatInput::Mutual;  ///< the SC2 and MAC estimators' correspondences
  CandidateConfig candidates;                      ///< TopK: neighbours per keypoint and direction
  VerifyConfig verify;                             ///< cloud-level verification (pose_verifier.hpp), off
                                                   ///< by default (top_k = 0; apply_scale() sets it at street scale)
  /// Free-space re-ranking of the estimators' best hypotheses (pose_verifier.hpp), on (top_k 10) wherever the
  /// surface-overlap verification is off; skipped for a cloud whose sensor (its frame origin) is far from it.
  FreeSpaceConfig free_space;
  bool refine_icp = false;  ///< point-to-plane ICP on the full clouds after RANSAC
  IcpConfig icp;
  TrustRule trust;
  /// Only with an inlier threshold looser than trust.inlier_distance: the kept pose is refit by least squares on
  /// the correspondences within the trust distance while their count grows (at least trust.min_inliers of them
  /// to start), so that the pose the trust rule judges is not a loose fit's average. Why: at a 0.3 m threshold
  /// the fit over everything within 0.3 m left 6-8 deg near misses with 50-110 matches within 5 cm, and the
  /// trust rule trusted them (README "Trust rule"). false: the estimator's pose as it is.
  bool polish_at_trust_distance = true;
};

/// Seconds spent describing one cloud, by stage (a stage the descriptor does not run stays 0).
struct FeatureTimes {
  double downsample = 0.0;  ///< voxel grid for keypoint sampling / the FPFH surface / the verification surface
  double keypoints = 0.0;
  double fpfh = 0.0;       ///< FPFH: normals + histograms
  double spheroids = 0.0;  ///< SCNN: patches + LRF + spherical voxels
  double network = 0.0;    ///< SCNN: TorchScript forward
  double total() const { return downsample + keypoints + fpfh + spheroids + network; }
};

/// Seconds spent per stage of one registration.
struct StageTimes {
  FeatureTimes source, target;  ///< zero when align() was given precomputed features
  double matching = 0.0;
  double ransac = 0.0;
  double sc2 = 0.0;     ///< the compatibility-guided estimator (0 when it did not run)
  double mac = 0.0;     ///< the maximal-clique estimator (0 when it did not run)
  double verify = 0.0;  ///< cloud-level verification (0 when off)
  double icp = 0.0;
  double total() const { return source.total() + target.total() + matching + ransac + sc2 + mac + verify + icp; }
};

/// Keypoints and their descriptors for one cloud; reusable across many registrations.
struct Features {
  Points keypoints;
  DescriptorMatrix descriptors;  ///< one L2-normalised row per keypoint
  /// the cloud's sensor in its frame, for the free-space re-ranking: the origin (0 0 0) unless the cloud was
  /// recentred (align() with offsets sets -offset)
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
  Points surface;  ///< the cloud voxel-downsampled for cloud-level verification (verification_surface); filled by
                   ///< describe() only when RegistrarConfig::verify is on. Empty: align() uses the keypoints.
  FeatureTimes times;
};

struct RegistrationResult {
  /// the estimator (or its RANSAC fallback) found a model; if false, T_target_source is not a result
  bool converged = false;
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();  ///< maps source points into the target frame
  int num_source_keypoints = 0;
  int num_target_keypoints = 0;
  int num_correspondences = 0;
  int num_inliers = 0;
  double inlier_ratio = 0.0;        ///< num_inliers / num_correspondences
  bool trusted = false;             ///< TrustRule verdict
  int trust_inliers = 0;            ///< correspondences within TrustRule::inlier_distance of the estimate
  double trust_inlier_ratio = 0.0;  ///< trust_inliers / num_correspondences
  double inlier_spread = 0.0;       ///< smallest principal std (m) of those inliers' target keypoints
  int ransac_iterations = 0;        ///< iterations RANSAC ran (its confidence test stops it before the cap)
  EstimatorKind estimator_requested = EstimatorKind::Ransac;  ///< RegistrarConfig::estimator
  EstimatorKind estimator = EstimatorKind::Ransac;            ///< whose hypothesis this is (Ransac, Sc2 or Mac)
  bool estimator_fallback = false;   ///< Sc2 / Mac requested, found no hypothesis, RANSAC's result used instead
  int ransac_verified_inliers = -1;  ///< Both / All: PCL's count of RANSAC's / SC2's / MAC's final transform at
  int sc2_verified_inliers = -1;     ///< the RANSAC threshold (-1: not run or not converged)
  int mac_verified_inliers = -1;
  int mac_candidates = 0;           ///< MAC: correspondences in its graph
  long mac_cliques = 0;             ///< MAC: maximal cliques found
  int mac_hypotheses = 0;           ///< MAC: selected cliques that gave a transform
  int sc2_hypotheses = 0;           ///< SC2: seeds that gave a hypothesis
  int sc2_candidates = 0;           ///< SC2: correspondences its graph was built on (after the cap)
  int verify_candidates = 0;        ///< verification on: hypotheses that competed by surface overlap
  double verify_overlap = -1.0;     ///< verification on: the kept transform's surface overlap (share)
  int verify_support = -1;          ///< verification with candidate_k: the kept transform's inliers over the
                                    ///< top-k candidates (-1: not counted)
  int free_space_candidates = 0;    ///< free-space re-ranking: hypotheses compared (0: it did not run)
  double free_space_share = -1.0;   ///< its kept transform's violating share (-1: not scored)
  bool free_space_changed = false;  ///< it kept another transform than the inlier count would
  bool verify_changed = false;      ///< verification on: it kept another transform than the inlier count would
  bool polished = false;            ///< polish_at_trust_distance moved the pose (num_inliers is the new pose's)
  bool icp_refined = false;         ///< ICP ran and converged; T_target_source is its result
  double icp_fitness = 0.0;         ///< ICP: mean squared distance of the final correspondences (m^2)
  double icp_rmse = 0.0;            ///< ICP: sqrt(icp_fitness) (m)
  Eigen::Vector3d source_offset = Eigen::Vector3d::Zero();  ///< frames the clouds were registered in:
  Eigen::Vector3d target_offset = Eigen::Vector3d::Zero();  ///< original point = offset + point (see align)
  Correspondences correspondences;                          ///< mutual matches (source/target keypoint indices)
  std::vector<int> inliers;                                 ///< indices into `correspondences`
  StageTimes times;
};

class Registrar {
 public:
  /// Loads the model once (SCNN mode); throws InputError for a bad model file or config.
  explicit Registrar(RegistrarConfig config = {});
  /// With a model loaded beforehand (load_model), e.g. to read its radius before choosing the scale, or to
  /// share one model among several registrars; ignored in FPFH mode.
  Registrar(RegistrarConfig config, std::shared_ptr<const ScnnModel> model);
  /// The SCNN model `config` names (model_path, or the bundled default), loaded with its inference settings.
  static std::shared_ptr<const ScnnModel> load_model(const RegistrarConfig& config);
  ~Registrar();
  Registrar(const Registrar&) = delete;
  Registrar& operator=(const Registrar&) = delete;

  const RegistrarConfig& config() const { return config_; }
  /// The loaded model (nullptr in FPFH mode).
  const ScnnModel* model() const { return model_.get(); }
  /// The patch/voxel setting the SCNN descriptor runs at: the model's, with config.radius when set.
  SpheroidConfig spheroid_config() const;

  /// The verification surface of a cloud (RegistrarConfig::verify's voxel), as describe() stores it.
  Points verification_surface(const Points& cloud) const;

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

  /// Registration of clouds stored relative to offsets (original = offset + point, as load_cloud returns
  /// clouds far from the origin): T_target_source maps original source to original target coordinates.
  RegistrationResult align(const Points& source, const Eigen::Vector3d& source_offset, const Points& target,
                           const Eigen::Vector3d& target_offset) const;

  /// Registration of clouds in double precision (e.g. georeferenced LiDAR, or read_cloud() output): both
  /// are moved by one offset, the target's centroid rounded to whole metres, before the conversion to
  /// float, so a pair gives the same estimate wherever its frame's origin is; T_target_source is in the
  /// original frames and the offset is recorded in the result.
  RegistrationResult align(const PointsD& source, const PointsD& target) const;

  // All const members are safe to call concurrently from several threads (network calls are
  // serialised inside ScnnModel; everything else is stateless).

 private:
  /// align(Points, Points) with each cloud's sensor position (Features::viewpoint) in its frame.
  RegistrationResult align_clouds(const Points& source, const Eigen::Vector3f& source_viewpoint, const Points& target,
                                  const Eigen::Vector3f& target_viewpoint) const;
  /// Fills f.descriptors for f.keypoints; `fpfh_surface` is the downsampled cloud in FPFH mode.
  void compute_descriptors(const Points& cloud, const Points& fpfh_surface, std::uint64_t seed, Features& f) const;

  RegistrarConfig config_;
  std::shared_ptr<const ScnnModel> model_;
};

}  // namespace spherenet
