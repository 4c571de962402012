// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/registrar.hpp>

#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include <algorithm>
#include <cmath>
#include <utility>

namespace spherenet {
namespace {

// Fewer points than this cannot give 3 non-degenerate correspondences worth an estimate.
constexpr std::size_t kMinCloudPoints = 10;

// Distinct random streams derived from the one user seed (the describers' patch stream is 2).
enum Stream : std::uint64_t { kKeypoints = 1, kRansac = 3 };

void check_cloud_size(const Points& cloud) {
  if (cloud.size() < kMinCloudPoints)
    throw InputError("cloud has " + std::to_string(cloud.size()) + " points, need at least " +
                     std::to_string(kMinCloudPoints));
}

// The result's view of a pose: its transform, inliers and their share of r.correspondences.
void set_pose(const Pose& pose, RegistrationResult& r) {
  r.num_correspondences = static_cast<int>(r.correspondences.size());
  r.converged = pose.converged;
  r.diagnostics.estimator = pose.estimator;
  if (!pose.converged) return;
  r.T_target_source = pose.T_target_source;
  r.inliers = pose.inliers;
  r.num_inliers = static_cast<int>(r.inliers.size());
  r.inlier_ratio = r.num_correspondences > 0 ? static_cast<double>(r.num_inliers) / r.num_correspondences : 0.0;
}

}  // namespace

DescriptorKind parse_descriptor_kind(const std::string& name) {
  if (name == "scnn") return DescriptorKind::Scnn;
  if (name == "fpfh") return DescriptorKind::Fpfh;
  throw InputError("unknown descriptor '" + name + "' (expected scnn or fpfh)");
}

std::string to_string(DescriptorKind kind) { return kind == DescriptorKind::Scnn ? "scnn" : "fpfh"; }

EstimatorKind parse_estimator_kind(const std::string& name) {
  if (name == "mac") return EstimatorKind::Mac;
  if (name == "ransac") return EstimatorKind::Ransac;
  throw InputError("unknown estimator '" + name + "' (expected mac or ransac)");
}

std::string to_string(EstimatorKind kind) { return kind == EstimatorKind::Mac ? "mac" : "ransac"; }

Registrar::Registrar(RegistrarConfig config) : Registrar(std::move(config), nullptr) {}

Registrar::Registrar(RegistrarConfig config, std::shared_ptr<const ScnnModel> model)
    : config_(std::move(config)), model_(std::move(model)) {
  check_config();
  if (config_.descriptor != DescriptorKind::Scnn) {
    model_.reset();
  } else {
    if (!model_) model_ = load_model(config_);
    config_.model_path = model_->path();
  }
  build_stages();
}

Registrar::~Registrar() = default;

void Registrar::check_config() const {
  const RegistrarConfig& c = config_;
  if (c.num_keypoints < 0) throw InputError("num_keypoints must be >= 0");
  for (std::size_t i = 0; i < c.keypoint_rounds.size(); ++i)
    if (c.keypoint_rounds[i] <= 0 || (i > 0 && c.keypoint_rounds[i] <= c.keypoint_rounds[i - 1]))
      throw InputError("keypoint rounds must be positive and increasing (e.g. 1000,2500)");
  if (!(c.ransac.inlier_threshold > 0.f)) throw InputError("the inlier threshold must be positive");
  if (!(c.radius >= 0.f) || !std::isfinite(c.radius))
    throw InputError("the support radius must be 0 (the model's) or a positive number of metres");
  if (c.ransac.max_iterations <= 0) throw InputError("RANSAC iterations must be positive");
  if (!(c.keypoint_voxel_size >= 0.f) || !std::isfinite(c.keypoint_voxel_size))
    throw InputError("the keypoint voxel must be 0 (the full cloud) or a positive number of metres");
  if (c.keypoint_voxel_min_points < 0)
    throw InputError("the keypoint voxel's minimum points must be >= 0 (0: from the cloud's density)");
  if (c.fpfh.surface_min_points < 0)
    throw InputError("the FPFH surface voxel's minimum points must be >= 0 (0: from the cloud's density)");
  if (c.estimator == EstimatorKind::Mac) check_mac_config(c.mac, c.ransac.inlier_threshold);
  if (c.mac_verify_candidates < 0) throw InputError("MAC verification candidates: k must be >= 0");
  check_verify_config(c.verify);
  check_free_space_config(c.free_space);
  if (!(c.trust.min_confidence <= 1.0)) throw InputError("trust rule: the confidence to trust must be at most 1");
}

// The chain, composed once: which describer, estimator and verifier this config asks for.
void Registrar::build_stages() {
  const RegistrarConfig& c = config_;
  threshold_ = c.ransac.inlier_threshold;
  if (model_)
    describer_ = std::make_unique<ScnnDescriber>(
        model_, spheroid_config(), KeypointSampling{c.keypoint_voxel_size, c.keypoint_voxel_min_points}, c.num_threads);
  else
    describer_ = std::make_unique<FpfhDescriber>(c.fpfh, c.num_threads);
  auto ransac = std::make_unique<RansacEstimator>(c.ransac, mix_seed(c.seed, kRansac));
  if (c.estimator == EstimatorKind::Mac)
    estimator_ = std::make_unique<FallbackEstimator>(
        std::make_unique<MacEstimator>(c.mac, c.mac_verify_candidates, c.num_threads), std::move(ransac));
  else
    estimator_ = std::move(ransac);
  // Surface overlap where it is asked for (street scale); free space everywhere else.
  if (c.verify.top_k > 0)
    verifier_ = std::make_unique<OverlapVerifier>(c.verify);
  else if (c.free_space.top_k > 0)
    verifier_ = std::make_unique<FreeSpaceVerifier>(c.free_space, c.verify.refine_rounds);
  confidence_ = &bundled_confidence_model(to_string(c.descriptor));
}

double Registrar::trust_threshold() const {
  return config_.trust.min_confidence >= 0.0 ? config_.trust.min_confidence : confidence_->threshold;
}

double Registrar::corroboration_threshold() const {
  return config_.trust.min_confidence >= 0.0 ? config_.trust.min_confidence : confidence_->corroboration_threshold;
}

std::shared_ptr<const ScnnModel> Registrar::load_model(const RegistrarConfig& config) {
  const std::string path = config.model_path.empty() ? default_model_path() : config.model_path;
  if (path.empty())
    throw InputError(
        "no SCNN model: the default model (models/spherenet_default.pt) is not installed; "
        "pass a model file or use the fpfh descriptor");
  return std::make_shared<const ScnnModel>(path, config.inference, config.num_threads);
}

SpheroidConfig Registrar::spheroid_config() const {
  SpheroidConfig sc = model_ ? model_->info().spheroid : SpheroidConfig{};
  sc.front_end = config_.front_end;
  if (config_.radius > 0.f) {
    sc.radius = config_.radius;  // the voxelizer normalises by R, so the network sees the same grid layout
    sc.voxel.radius = config_.radius;
  }
  return sc;
}

Points Registrar::verification_surface(const Points& cloud) const {
  return verifier_ ? verifier_->surface(cloud, threshold_) : Points();
}

void Registrar::add_surfaces(const Points& cloud, Features& f) const {
  Stopwatch watch;
  if (verifier_) f.surface = verification_surface(cloud);
  if (f.evidence_surface.empty()) f.evidence_surface = evidence_surface(cloud, config_.trust.inlier_distance);
  f.times.downsample += watch.seconds();
}

Registrar::Draw Registrar::start_draw(const Points& cloud, std::uint64_t stream, Features& f) const {
  check_cloud_size(cloud);
  Stopwatch watch;
  SamplingCopy copy = describer_->sampling_copy(cloud);
  // By default the keypoints' grid is the evidence surface's (both R / 6): one sort of the cloud serves both.
  if (copy.voxel_size > 0.f && copy.voxel_size == config_.trust.inlier_distance)
    f.evidence_surface = std::move(copy.every_voxel);
  Draw d{std::move(copy.points), mix_seed(config_.seed, stream), nullptr};
  f.times.downsample += watch.seconds();
  watch.reset();
  d.prepared = describer_->prepare(cloud);
  f.times.spheroids += watch.seconds();
  return d;
}

bool Registrar::grow(const Points& cloud, const Draw& draw, int count, Features& f) const {
  Stopwatch watch;
  const Points& base = draw.copy.empty() ? cloud : draw.copy;
  const std::vector<int> indices = random_keypoint_indices(base.size(), count, mix_seed(draw.seed, kKeypoints));
  const std::size_t first = f.keypoints.size();
  if (indices.size() <= first) return false;
  for (std::size_t i = first; i < indices.size(); ++i)
    f.keypoints.push_back(base[static_cast<std::size_t>(indices[i])]);
  f.times.keypoints += watch.seconds();
  describer_->compute(cloud, base, draw.seed, f, first, draw.prepared.get());
  return true;
}

Features Registrar::describe(const Points& cloud, std::uint64_t stream) const {
  Features f;
  const Draw draw = start_draw(cloud, stream, f);
  grow(cloud, draw, config_.num_keypoints, f);
  add_surfaces(cloud, f);
  return f;
}

std::vector<int> Registrar::round_counts() const {
  std::vector<int> counts;
  if (config_.num_keypoints > 0)
    for (const int c : config_.keypoint_rounds)
      if (c < config_.num_keypoints) counts.push_back(c);
  counts.push_back(config_.num_keypoints);
  return counts;
}

Features leading(const Features& f, int count) {
  Features out;
  const auto n = std::min<std::size_t>(f.keypoints.size(), static_cast<std::size_t>(std::max(count, 0)));
  out.keypoints.assign(f.keypoints.begin(), f.keypoints.begin() + static_cast<std::ptrdiff_t>(n));
  out.descriptors = f.descriptors.topRows(static_cast<Eigen::Index>(n));
  out.viewpoint = f.viewpoint;
  out.surface = f.surface;
  out.evidence_surface = f.evidence_surface;
  return out;
}

RegistrationResult Registrar::run_rounds(const std::function<bool(int, Features&, Features&)>& next, Features& source,
                                         Features& target) const {
  RegistrationResult r;
  const std::vector<int> counts = round_counts();
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (!next(counts[i], source, target) && i > 0) break;  // every point is a keypoint already
    r = align(source, target);
    r.diagnostics.keypoint_rounds = static_cast<int>(i) + 1;
    if (r.trusted) break;
  }
  return r;
}

RegistrationResult Registrar::align_rounds(const Features& source, const Features& target) const {
  std::size_t used = 0;
  Features s, t;
  return run_rounds(
      [&](int count, Features& s_round, Features& t_round) {
        s_round = leading(source, count);
        t_round = leading(target, count);
        const std::size_t n = std::max(s_round.keypoints.size(), t_round.keypoints.size());
        const bool grew = n > used;
        used = n;
        return grew;
      },
      s, t);
}

Features Registrar::describe_at(const Points& cloud, Points keypoints, std::uint64_t stream) const {
  check_cloud_size(cloud);
  Features f;
  f.keypoints = std::move(keypoints);
  const Points surface = describer_->surface_for_given_keypoints(cloud);
  describer_->compute(cloud, surface.empty() ? cloud : surface, mix_seed(config_.seed, stream), f, 0, nullptr);
  add_surfaces(cloud, f);
  return f;
}

// The stages in order, each once: match -> estimate -> verify -> refit at the trust distance -> verdict.
RegistrationResult Registrar::align(const Features& source, const Features& target) const {
  RegistrationResult r;
  Stopwatch watch;
  MatchSet matches = match_features(source.descriptors, target.descriptors, config_.matcher, estimator_->candidate_k(),
                                    config_.num_threads);
  r.times.matching = watch.seconds();
  const int keep = verifier_ ? verifier_->keep_hypotheses() : 0;
  const Estimate estimate = estimator_->estimate(source.keypoints, target.keypoints, matches, threshold_, keep);
  record_estimate(estimate, source, target, r);
  Pose pose = pose_of(estimate);
  if (verifier_)
    pose =
        verifier_->select(source, target, matches, estimate, std::move(pose), threshold_, r.diagnostics.verification);
  r.times.verify = r.diagnostics.verification.seconds;
  r.diagnostics.polished = refit_pose(source, target, matches.mutual, pose);
  r.correspondences = std::move(matches.mutual);
  set_pose(pose, r);
  judge(source, target, estimate, r);
  return r;
}

void Registrar::record_estimate(const Estimate& e, const Features& source, const Features& target,
                                RegistrationResult& r) const {
  RegistrationDiagnostics& d = r.diagnostics;
  d.num_source_keypoints = static_cast<int>(source.keypoints.size());
  d.num_target_keypoints = static_cast<int>(target.keypoints.size());
  d.estimator_requested = estimator_->name();
  d.estimator_fallback = e.fallback;
  d.estimate = e.stats;
  r.times.ransac = e.stats.ransac_seconds;
  r.times.mac = e.stats.mac_seconds;
}

bool Registrar::refit_pose(const Features& source, const Features& target, const Correspondences& mutual,
                           Pose& pose) const {
  if (!pose.converged || !config_.polish_at_trust_distance ||
      !refit_at_trust_distance(source.keypoints, target.keypoints, mutual, threshold_, config_.trust,
                               pose.T_target_source))
    return false;
  pose.inliers = registration_inliers(source.keypoints, target.keypoints, mutual, pose.T_target_source, threshold_);
  return true;
}

void Registrar::judge(const Features& source, const Features& target, const Estimate& estimate,
                      RegistrationResult& r) const {
  if (!r.converged) return;
  RegistrationDiagnostics& d = r.diagnostics;
  EvidenceContext context;
  for (const PoseCandidate& h : estimate.hypotheses) context.rivals.push_back(h.T);
  context.free_space_share = d.verification.free_space_share;
  context.surface = surface_evidence(source.evidence_surface, source.viewpoint, target.evidence_surface,
                                     target.viewpoint, r.T_target_source, config_.trust.inlier_distance);
  d.trust = trust_evidence(source.keypoints, target.keypoints, r.correspondences, r.T_target_source,
                           config_.trust.inlier_distance, context);
  const ConfidenceFeatures features = confidence_features(d.trust, config_.trust.inlier_distance);
  r.confidence = confidence_->probability(features);
  d.confidence_threshold = trust_threshold();
  r.trusted = confidence_->trusts(r.confidence, features, d.confidence_threshold);
}

RegistrationResult Registrar::align(const Points& source, const Points& target) const {
  return align_clouds(source, Eigen::Vector3f::Zero(), target, Eigen::Vector3f::Zero());
}

RegistrationResult Registrar::align_clouds(const Points& source, const Eigen::Vector3f& source_viewpoint,
                                           const Points& target, const Eigen::Vector3f& target_viewpoint) const {
  Features src, tgt;
  const Draw source_draw = start_draw(source, 0, src), target_draw = start_draw(target, 1, tgt);
  src.viewpoint = source_viewpoint;
  tgt.viewpoint = target_viewpoint;
  add_surfaces(source, src);
  add_surfaces(target, tgt);
  RegistrationResult r = run_rounds(
      [&](int count, Features& s, Features& t) {
        const bool grew_source = grow(source, source_draw, count, s);
        const bool grew_target = grow(target, target_draw, count, t);
        return grew_source || grew_target;
      },
      src, tgt);
  r.times.source = src.times;
  r.times.target = tgt.times;
  if (config_.refine_icp && r.converged) {
    Stopwatch watch;
    const IcpResult icp = refine_icp(source, target, r.T_target_source, config_.icp);
    if (icp.converged) {
      r.T_target_source = icp.T_target_source;
      r.icp_refined = true;
      r.diagnostics.icp_fitness = icp.fitness;
      r.diagnostics.icp_rmse = icp.rmse;
    }
    r.times.icp = watch.seconds();
  }
  return r;
}

RegistrationResult Registrar::align(const Points& source, const Eigen::Vector3d& source_offset, const Points& target,
                                    const Eigen::Vector3d& target_offset) const {
  // Each file's sensor is taken at its own origin (FreeSpaceConfig), which the offset moved to -offset.
  RegistrationResult r = align_clouds(source, (-source_offset).cast<float>(), target, (-target_offset).cast<float>());
  r.source_offset = source_offset;
  r.target_offset = target_offset;
  if (!r.converged) return r;
  r.T_target_source = in_original_frames(r.T_target_source, source_offset, target_offset);
  return r;
}

RegistrationResult Registrar::align(const PointsD& source, const PointsD& target) const {
  const Eigen::Vector3d offset = recentring_offset(target);
  return align(to_float(source, offset), offset, to_float(target, offset), offset);
}

Eigen::Vector3d recentring_offset(const PointsD& cloud) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : cloud) centroid += p;
  if (!cloud.empty()) centroid /= static_cast<double>(cloud.size());
  // Whole metres: the same cloud shifted by whole metres gets exactly the same float coordinates.
  return centroid.array().round().matrix();
}

Eigen::Matrix4d in_original_frames(const Eigen::Matrix4d& T_local, const Eigen::Vector3d& source_offset,
                                   const Eigen::Vector3d& target_offset) {
  // T_local maps (source - o_s) to (target - o_t), so in the original frames
  // T = translate(o_t) T_local translate(-o_s): rotation unchanged, t = t' + o_t - R o_s (in double).
  Eigen::Matrix4d T = T_local;
  T.topRightCorner<3, 1>() += target_offset - T_local.topLeftCorner<3, 3>() * source_offset;
  return T;
}

}  // namespace spherenet
