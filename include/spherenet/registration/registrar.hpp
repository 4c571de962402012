// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The pipeline: stages built once from one plain config and run in order.
//   describe (SCNN or FPFH: keypoints on a voxel copy, one descriptor each) -> match (mutual nearest
//   neighbours + top-k candidates) -> estimate (MAC with a RANSAC fallback, or RANSAC) -> verify (free space
//   indoors, surface overlap at street scale) -> refit at the trust distance -> verdict -> [ICP]
#include <spherenet/features/describer.hpp>
#include <spherenet/features/fpfh.hpp>
#include <spherenet/features/scnn_model.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/registration/confidence.hpp>
#include <spherenet/registration/estimator.hpp>
#include <spherenet/registration/hypothesis_verifier.hpp>
#include <spherenet/registration/icp.hpp>
#include <spherenet/registration/mac_estimator.hpp>
#include <spherenet/registration/matcher.hpp>
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/scale.hpp>
#include <spherenet/registration/trust.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace spherenet {

enum class DescriptorKind { Scnn, Fpfh };
DescriptorKind parse_descriptor_kind(const std::string& name);  ///< "scnn" | "fpfh"; InputError otherwise
std::string to_string(DescriptorKind kind);

/// Which estimator turns the correspondences into a transform. Mac: maximal cliques (mac_estimator.hpp),
/// RANSAC its fallback; Ransac: PCL correspondence RANSAC with a least-squares refit (ransac.hpp).
enum class EstimatorKind { Mac, Ransac };
EstimatorKind parse_estimator_kind(const std::string& name);  ///< "mac" | "ransac"; InputError otherwise
std::string to_string(EstimatorKind kind);

struct RegistrarConfig {
  DescriptorKind descriptor = DescriptorKind::Scnn;
  std::string model_path;  ///< SCNN model; empty: the bundled default model
  float radius = 0.f;      ///< support radius R (m) of the SCNN patches: 0 = the model's own (0.30 m for the default
                           ///< model). The distances below are absolute; apply_radius() (scale.hpp) sets them all
                           ///< from one R, choose_radius() picks R from the data.
  /// SCNN: keypoints are sampled on a copy of the cloud downsampled to this voxel (R / 6; 0 = on the full cloud),
  /// so they spread over the surface instead of crowding where the sensor was close; patches always come from the
  /// full cloud. Voxels of stray points are left out (keypoint_voxel_min_points).
  float keypoint_voxel_size = 0.05f;
  int keypoint_voxel_min_points = 0;  ///< a voxel of the keypoint copy needs this many points (0: from the cloud's
                                      ///< density, stray_voxel_min_points in voxel_grid.hpp; 1: every voxel)
  int num_keypoints = 5000;           ///< random keypoints per cloud, drawn from the voxel copy (all of it if fewer)
  /// Effort that adapts: the keypoint counts tried first, each round only while the result is not trusted,
  /// then num_keypoints. A round keeps the keypoints and descriptors of the one before and adds to them
  /// (the draw is prefix-stable). Counts at or above num_keypoints are skipped; empty: num_keypoints at once.
  std::vector<int> keypoint_rounds = {500, 1000, 2500};
  std::uint64_t seed = 42;                ///< keypoints, patch sampling and RANSAC all derive from it
  int num_threads = 0;                    ///< OpenMP and libtorch threads; <= 0: resolve_threads (OMP_NUM_THREADS/all)
  FpfhConfig fpfh;                        ///< FPFH mode: keypoints are drawn from the fpfh.voxel_size cloud
  InferenceConfig inference;              ///< network batch size and precision
  FrontEnd front_end = kDefaultFrontEnd;  ///< SCNN patch front end (spheroid_generator.hpp)
  MatcherConfig matcher;
  RansacConfig ransac;  ///< ransac.inlier_threshold is the threshold of every estimator and verifier
  /// Default MAC: on four synthetic low-overlap sets it registered 6-26 points more than RANSAC at a fraction
  /// of its cost (docs/results/estimator_ablation.md); apply_scale() sets RANSAC at street scale.
  EstimatorKind estimator = EstimatorKind::Mac;
  MacConfig mac;
  /// > 0: MAC's clique fits are verified (and the winner refit) over the top-k candidates of both directions
  /// (MacEstimator); 0: over the mutual matches.
  int mac_verify_candidates = 3;
  /// Surface-overlap verification (pose_verifier.hpp): off (top_k = 0) except at street scale (apply_scale).
  VerifyConfig verify;
  /// Free-space re-ranking of the best hypotheses (pose_verifier.hpp), wherever the surface-overlap
  /// verification is off.
  FreeSpaceConfig free_space;
  bool refine_icp = false;  ///< point-to-plane ICP on the full clouds after the estimate
  IcpConfig icp;
  TrustRule trust;
  /// With an inlier threshold looser than trust.inlier_distance, the kept pose is refit on the correspondences
  /// within the trust distance (refit_at_trust_distance), so that the verdict judges a tight fit.
  bool polish_at_trust_distance = true;
};

/// The first `count` keypoints of `f` and their descriptors (all when it has fewer); viewpoint and surface kept.
Features leading(const Features& f, int count);

/// Seconds spent per stage of one registration.
struct StageTimes {
  FeatureTimes source, target;  ///< zero when align() was given precomputed features
  double matching = 0.0;
  double ransac = 0.0;
  double mac = 0.0;     ///< the maximal-clique estimator (0 when it did not run)
  double verify = 0.0;  ///< the verify stage (0 when none ran)
  double icp = 0.0;
  double total() const { return source.total() + target.total() + matching + ransac + mac + verify + icp; }
};

/// What the stages found on the way, for studies and for people who want to know why.
struct RegistrationDiagnostics {
  int num_source_keypoints = 0;
  int num_target_keypoints = 0;
  int keypoint_rounds = 1;            ///< rounds of RegistrarConfig::keypoint_rounds that ran (the last one counts)
  std::string estimator_requested;    ///< RegistrarConfig::estimator ("mac", "ransac")
  std::string estimator;              ///< whose hypothesis the result is
  bool estimator_fallback = false;    ///< MAC found no hypothesis; RANSAC's result was used instead
  EstimateStats estimate;             ///< RANSAC iterations, MAC graph / clique / hypothesis counts
  VerifyReport verification;          ///< what the verify stage compared and kept
  TrustEvidence trust;                ///< what the confidence was judged on
  double confidence_threshold = 0.0;  ///< trusted from this confidence on (Registrar::trust_threshold)
  bool polished = false;              ///< the refit at the trust distance moved the pose
  double icp_fitness = 0.0;           ///< ICP: mean squared distance of the final correspondences (m^2)
  double icp_rmse = 0.0;              ///< ICP: sqrt(icp_fitness) (m)
};

struct RegistrationResult {
  /// a transform was found; if false, T_target_source is not a result
  bool converged = false;
  Eigen::Matrix4d T_target_source = Eigen::Matrix4d::Identity();  ///< maps source points into the target frame
  bool trusted = false;  ///< confidence >= the TrustRule's threshold, inliers spread at least R / 3
  /// The probability that the alignment is right (RRE < 15 deg, RTE < R), from the bundled confidence model
  /// (confidence.hpp); 0 unless converged.
  double confidence = 0.0;
  int num_correspondences = 0;
  int num_inliers = 0;
  double inlier_ratio = 0.0;                                ///< num_inliers / num_correspondences
  bool icp_refined = false;                                 ///< ICP ran and converged; T_target_source is its result
  Eigen::Vector3d source_offset = Eigen::Vector3d::Zero();  ///< frames the clouds were registered in:
  Eigen::Vector3d target_offset = Eigen::Vector3d::Zero();  ///< original point = offset + point (see align)
  Correspondences correspondences;                          ///< mutual matches (source/target keypoint indices)
  std::vector<int> inliers;                                 ///< indices into `correspondences`
  StageTimes times;
  RegistrationDiagnostics diagnostics;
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
  /// The confidence from which a result is trusted (TrustRule::min_confidence, or the model's threshold).
  double trust_threshold() const;
  /// The confidence from which results that cycles confirm may be kept (ConfidenceModel::corroboration_threshold;
  /// TrustRule::min_confidence where set).
  double corroboration_threshold() const;
  /// The loaded model (nullptr in FPFH mode).
  const ScnnModel* model() const { return model_.get(); }
  /// The patch/voxel setting the SCNN descriptor runs at: the model's, with config.radius when set.
  SpheroidConfig spheroid_config() const;

  /// The verification surface of a cloud (RegistrarConfig::verify's voxel), as describe() stores it.
  Points verification_surface(const Points& cloud) const;
  /// Sets f.surface (where the verify stage needs one) and f.evidence_surface of the cloud f describes, as
  /// describe() does (descriptor caches do not hold them); the time counts as downsampling. An evidence
  /// surface already there (made from the keypoints' grid when both are at the trust distance) is kept.
  void add_surfaces(const Points& cloud, Features& f) const;

  /// (a) keypoints + descriptors of one cloud. `stream` separates the random streams of different
  /// clouds under one seed (e.g. 0 for source, 1 for target). Throws InputError for too few points.
  Features describe(const Points& cloud, std::uint64_t stream = 0) const;

  /// (a') descriptors at given keypoints (e.g. a benchmark's official keypoint files), with the same
  /// descriptor settings and seeding as describe().
  Features describe_at(const Points& cloud, Points keypoints, std::uint64_t stream = 0) const;

  /// (b) registration of two precomputed feature sets.
  RegistrationResult align(const Features& source, const Features& target) const;

  /// The keypoint count of each round (RegistrarConfig::keypoint_rounds below num_keypoints, then num_keypoints).
  std::vector<int> round_counts() const;
  /// (b') what align() on clouds computes, from features describe() made at num_keypoints: each round
  /// aligns their first round_counts()[i] keypoints (the keypoints and patches a smaller describe() would
  /// have drawn), until a result is trusted.
  RegistrationResult align_rounds(const Features& source, const Features& target) const;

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
  /// A cloud's keypoint sampling, kept between rounds: the describer's copy (empty: the cloud), the seed,
  /// and what the describer keeps of the cloud (Describer::prepare).
  struct Draw {
    Points copy;
    std::uint64_t seed = 0;
    std::unique_ptr<PreparedCloud> prepared;
  };
  Draw start_draw(const Points& cloud, std::uint64_t stream, Features& f) const;
  /// f grown to the first `count` keypoints of the draw, with their descriptors; whether any were added.
  bool grow(const Points& cloud, const Draw& draw, int count, Features& f) const;
  /// The keypoint rounds, the one loop of align(clouds) and align_rounds: `next(count, s, t)` makes the
  /// round's features in s and t and says whether either has keypoints the round before did not.
  RegistrationResult run_rounds(const std::function<bool(int, Features&, Features&)>& next, Features& source,
                                Features& target) const;
  /// align(Points, Points) with each cloud's sensor position (Features::viewpoint) in its frame.
  RegistrationResult align_clouds(const Points& source, const Eigen::Vector3f& source_viewpoint, const Points& target,
                                  const Eigen::Vector3f& target_viewpoint) const;
  void check_config() const;
  void build_stages();
  void record_estimate(const Estimate& estimate, const Features& source, const Features& target,
                       RegistrationResult& r) const;
  /// The refit at the trust distance (RegistrarConfig::polish_at_trust_distance); whether it moved the pose.
  bool refit_pose(const Features& source, const Features& target, const Correspondences& mutual, Pose& pose) const;
  /// The verdict on a converged result.
  void judge(const Features& source, const Features& target, const Estimate& estimate, RegistrationResult& r) const;

  RegistrarConfig config_;
  std::shared_ptr<const ScnnModel> model_;
  const ConfidenceModel* confidence_ = nullptr;  // the bundled model of the descriptor
  float threshold_ = 0.f;                        // the estimators' and verifiers' inlier threshold
  std::unique_ptr<Describer> describer_;
  std::unique_ptr<Estimator> estimator_;
  std::unique_ptr<HypothesisVerifier> verifier_;  // nullptr: none
};

/// The offset align(PointsD, PointsD) moves a pair by (the target's): the cloud's centroid rounded to whole
/// metres. Callers that describe clouds one by one (multiway) recentre each by its own and set
/// Features::viewpoint to -offset, as align does.
Eigen::Vector3d recentring_offset(const PointsD& cloud);

/// A transform estimated between clouds stored relative to offsets (original = offset + point), in the
/// original frames.
Eigen::Matrix4d in_original_frames(const Eigen::Matrix4d& T_local, const Eigen::Vector3d& source_offset,
                                   const Eigen::Vector3d& target_offset);

}  // namespace spherenet
