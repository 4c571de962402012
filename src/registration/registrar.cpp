// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/registrar.hpp>

#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace spherenet {
namespace {

// Fewer points than this cannot give 3 non-degenerate correspondences worth a RANSAC.
constexpr std::size_t kMinCloudPoints = 10;

// Least-squares rounds of polish_at_trust_distance (it stops as soon as its inlier set stops growing).
constexpr int kPolishRounds = 10;

// Distinct random streams derived from the one user seed.
enum Stream : std::uint64_t { kKeypoints = 1, kPatches = 2, kRansac = 3 };

// Fills the trust fields of a converged result from its correspondences (see TrustRule).
void judge_trust(const Points& source, const Points& target, const TrustRule& rule, RegistrationResult& r) {
  if (!r.converged) return;
  const Eigen::Matrix3f R = r.T_target_source.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = r.T_target_source.topRightCorner<3, 1>().cast<float>();
  const float d2 = rule.inlier_distance * rule.inlier_distance;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> inliers;
  for (const Correspondence& c : r.correspondences) {
    const Point& s = source[static_cast<std::size_t>(c.source)];
    const Point& q = target[static_cast<std::size_t>(c.target)];
    if ((R * s + t - q).squaredNorm() > d2) continue;
    inliers.push_back(q.cast<double>());
    mean += inliers.back();
  }
  r.trust_inliers = static_cast<int>(inliers.size());
  r.trust_inlier_ratio = r.num_correspondences > 0 ? static_cast<double>(r.trust_inliers) / r.num_correspondences : 0.0;
  if (inliers.size() >= 3) {
    mean /= static_cast<double>(inliers.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& q : inliers) cov += (q - mean) * (q - mean).transpose();
    cov /= static_cast<double>(inliers.size());
    const double smallest =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov, Eigen::EigenvaluesOnly).eigenvalues()(0);
    r.inlier_spread = std::sqrt(std::max(0.0, smallest));
  }
  r.trusted = r.trust_inliers >= rule.min_inliers && r.trust_inlier_ratio >= rule.min_inlier_ratio &&
              r.inlier_spread >= rule.min_spread && !(r.free_space_share > rule.max_free_space_share);
}

// RegistrarConfig::polish_at_trust_distance: a threshold looser than the trust distance lets the fit average
// correspondences that are off by up to the threshold; the pose is refit on the tight set (while it grows) and
// its inliers at the threshold re-counted.
void polish_at_trust_distance(const Points& source, const Points& target, const RegistrarConfig& config,
                              RegistrationResult& r) {
  const float threshold = config.ransac.inlier_threshold;
  const float tight = config.trust.inlier_distance;
  if (!r.converged || !(tight < threshold)) return;
  if (correspondence_inliers(source, target, r.correspondences, r.T_target_source, tight).size() <
      static_cast<std::size_t>(std::max(3, config.trust.min_inliers)))
    return;
  Eigen::Matrix4d T = r.T_target_source;
  refine_on_inliers(source, target, r.correspondences, tight, kPolishRounds, T);
  if (T == r.T_target_source) return;
  r.T_target_source = T;
  r.polished = true;
  r.inliers = registration_inliers(source, target, r.correspondences, T, threshold);  // as the estimators count
  r.num_inliers = static_cast<int>(r.inliers.size());
  r.inlier_ratio = r.num_correspondences > 0 ? static_cast<double>(r.num_inliers) / r.num_correspondences : 0.0;
}

// describe()/describe_at(): the surface the verification scores against, only when it is on (its time
// counts as downsampling).
void add_verification_surface(const Points& cloud, const RegistrarConfig& config, Features& f) {
  if (config.verify.top_k <= 0) return;
  Stopwatch watch;
  f.surface = verification_surface(cloud, config.verify, config.ransac.inlier_threshold);
  f.times.downsample += watch.seconds();
}

Correspondences ranked_candidates(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                  const CandidateConfig& config, int threads);

// Cloud-level verification (RegistrarConfig::verify): the final transforms of the estimators that ran and
// their best top_k distinct raw hypotheses, each refit on its inliers, compete by surface overlap
// (choose_by_overlap). The inlier-count choice already in `r` is replaced when another candidate wins.
EstimatorKind kind_of_tag(int tag) {
  return tag == 1 ? EstimatorKind::Sc2 : tag == 2 ? EstimatorKind::Mac : EstimatorKind::Ransac;
}
int tag_of(EstimatorKind kind) { return kind == EstimatorKind::Sc2 ? 1 : kind == EstimatorKind::Mac ? 2 : 0; }

// The hypotheses the verification stages compare: the count-based choice in `r` first (so that it wins every
// tie), the other estimators' results, then each pool's distinct raw hypotheses refit on their inliers.
struct PoseCandidates {
  std::vector<PoseCandidate> poses;
  std::vector<std::vector<int>> inliers;  // over r.correspondences, one list per pose
};

PoseCandidates collect_candidates(const Features& source, const Features& target, const RansacResult& sac,
                                  const CompatResult& sc2, const MacResult& mac, float threshold, int refine_rounds,
                                  const RegistrationResult& r) {
  PoseCandidates c;
  const auto add = [&](const Eigen::Matrix4d& T, std::vector<int> in, int tag) {
    c.poses.push_back({T, static_cast<int>(in.size()), -1.0, tag});
    c.inliers.push_back(std::move(in));
  };
  if (r.converged) add(r.T_target_source, r.inliers, tag_of(r.estimator));
  const auto add_final = [&](bool converged, const Eigen::Matrix4d& T, const std::vector<int>& in, int tag) {
    if (converged && !(r.converged && T == r.T_target_source)) add(T, in, tag);
  };
  add_final(sac.converged, sac.T_target_source, sac.inliers, 0);
  add_final(sc2.converged, sc2.T_target_source, sc2.inliers, 1);
  add_final(mac.converged, mac.T_target_source, mac.inliers, 2);
  for (const std::vector<PoseCandidate>* pool : {&sac.hypotheses, &sc2.hypotheses, &mac.hypotheses})
    for (const PoseCandidate& h : *pool) {
      Eigen::Matrix4d T = h.T;
      std::vector<int> in =
          refine_on_inliers(source.keypoints, target.keypoints, r.correspondences, threshold, refine_rounds, T);
      if (in.size() >= 3) add(T, std::move(in), h.source);
    }
  return c;
}

// Each pose's inliers over `list` (the support the verification stages score).
std::vector<int> support_counts(const Features& source, const Features& target, const Correspondences& list,
                                const std::vector<PoseCandidate>& poses, float threshold) {
  std::vector<int> support;
  for (const PoseCandidate& p : poses)
    support.push_back(
        static_cast<int>(correspondence_inliers(source.keypoints, target.keypoints, list, p.T, threshold).size()));
  return support;
}

// Replaces the result's transform by candidate k when it is not the count-based choice (index 0 when converged);
// returns whether it did.
bool adopt_candidate(PoseCandidates& c, int k, RegistrationResult& r) {
  const bool changed = r.converged ? k != 0 : true;
  if (!changed) return false;
  const PoseCandidate& best = c.poses[static_cast<std::size_t>(k)];
  r.converged = true;
  r.T_target_source = best.T;
  r.inliers = std::move(c.inliers[static_cast<std::size_t>(k)]);
  r.num_inliers = static_cast<int>(r.inliers.size());
  r.inlier_ratio = r.num_correspondences > 0 ? static_cast<double>(r.num_inliers) / r.num_correspondences : 0.0;
  r.estimator = kind_of_tag(best.source);
  return true;
}

void verify_by_overlap(const Features& source, const Features& target, const RansacResult& sac, const CompatResult& sc2,
                       const MacResult& mac, const VerifyConfig& vc, float threshold, int threads,
                       RegistrationResult& r) {
  Stopwatch watch;
  PoseCandidates c = collect_candidates(source, target, sac, sc2, mac, threshold, vc.refine_rounds, r);
  r.verify_candidates = static_cast<int>(c.poses.size());
  if (c.poses.empty()) {
    r.times.verify = watch.seconds();
    return;
  }
  const Points& src = source.surface.empty() ? source.keypoints : source.surface;
  const Points& dst = target.surface.empty() ? target.keypoints : target.surface;
  const SurfaceOverlap overlap(src, dst, vc.distance_ratio * threshold, vc.max_source_points);
  // Optional richer support: each candidate's inliers over the top-k candidates of both directions.
  std::vector<int> support;
  if (vc.candidate_k > 0) {
    CandidateConfig cc;
    cc.k = vc.candidate_k;
    support = support_counts(source, target, ranked_candidates(source.descriptors, target.descriptors, cc, threads),
                             c.poses, threshold);
  }
  const int k = choose_by_overlap(c.poses, overlap, vc.min_inlier_share, vc.overlap_only, vc.inliers_only,
                                  vc.candidate_k > 0 ? &support : nullptr);
  r.verify_overlap = c.poses[static_cast<std::size_t>(k)].overlap;
  if (!support.empty()) r.verify_support = support[static_cast<std::size_t>(k)];
  r.verify_changed = adopt_candidate(c, k, r);
  r.times.verify = watch.seconds();
}

// The free-space test assumes the sensor at `viewpoint`; a viewpoint far from the cloud (a file in a world or
// georeferenced frame, recentred) cannot be its sensor, and then the test is skipped. "Far": beyond twice the
// keypoints' bounding-box diagonal from their centroid.
bool plausible_viewpoint(const Points& keypoints, const Eigen::Vector3f& viewpoint) {
  if (keypoints.empty()) return false;
  Eigen::Vector3f lo = keypoints.front(), hi = keypoints.front();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Point& p : keypoints) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    sum += p.cast<double>();
  }
  const Eigen::Vector3f centroid = (sum / static_cast<double>(keypoints.size())).cast<float>();
  return (viewpoint - centroid).norm() <= 2.f * (hi - lo).norm();
}

// RegistrarConfig::free_space (see FreeSpaceConfig), for clouds of at least min_keypoints keypoints whose sensors
// can be at their viewpoints: the candidates re-ranked by their support over `support_list`
// (the list the estimator verified over) and their free-space share over both clouds' keypoints.
void rerank_by_free_space(const Features& source, const Features& target, const RansacResult& sac,
                          const CompatResult& sc2, const MacResult& mac, const Correspondences& support_list,
                          const FreeSpaceConfig& fc, float threshold, int refine_rounds, RegistrationResult& r) {
  const std::size_t min_keypoints = static_cast<std::size_t>(fc.min_keypoints);
  if (source.keypoints.size() < min_keypoints || target.keypoints.size() < min_keypoints ||
      !plausible_viewpoint(source.keypoints, source.viewpoint) ||
      !plausible_viewpoint(target.keypoints, target.viewpoint))
    return;
  Stopwatch watch;
  PoseCandidates c = collect_candidates(source, target, sac, sc2, mac, threshold, refine_rounds, r);
  r.free_space_candidates = static_cast<int>(c.poses.size());
  if (c.poses.empty()) return;
  const float margin = fc.margin_ratio * threshold;
  const FreeSpace source_space(source.keypoints, source.viewpoint, fc.bin_deg, margin);
  const FreeSpace target_space(target.keypoints, target.viewpoint, fc.bin_deg, margin);
  for (PoseCandidate& p : c.poses)
    p.free_space = free_space_share(source_space, target_space, source.keypoints, target.keypoints, p.T);
  const int k = choose_by_free_space(c.poses, support_counts(source, target, support_list, c.poses, threshold),
                                     fc.min_inlier_share, fc.power);
  r.free_space_share = c.poses[static_cast<std::size_t>(k)].free_space;
  r.free_space_changed = adopt_candidate(c, k, r);
  r.times.verify += watch.seconds();
}

}  // namespace

DescriptorKind parse_descriptor_kind(const std::string& name) {
  if (name == "scnn") return DescriptorKind::Scnn;
  if (name == "fpfh") return DescriptorKind::Fpfh;
  throw InputError("unknown descriptor '" + name + "' (expected scnn or fpfh)");
}

std::string to_string(DescriptorKind kind) { return kind == DescriptorKind::Scnn ? "scnn" : "fpfh"; }

EstimatorKind parse_estimator_kind(const std::string& name) {
  if (name == "ransac") return EstimatorKind::Ransac;
  if (name == "sc2") return EstimatorKind::Sc2;
  if (name == "both") return EstimatorKind::Both;
  if (name == "mac") return EstimatorKind::Mac;
  if (name == "all") return EstimatorKind::All;
  throw InputError("unknown estimator '" + name + "' (expected ransac, sc2, both, mac or all)");
}

std::string to_string(EstimatorKind kind) {
  switch (kind) {
    case EstimatorKind::Ransac: return "ransac";
    case EstimatorKind::Sc2: return "sc2";
    case EstimatorKind::Both: return "both";
    case EstimatorKind::Mac: return "mac";
    case EstimatorKind::All: return "all";
  }
  return "?";
}

CompatInput parse_compat_input(const std::string& name) {
  if (name == "mutual") return CompatInput::Mutual;
  if (name == "topk") return CompatInput::TopK;
  throw InputError("unknown SC2 input '" + name + "' (expected mutual or topk)");
}

std::string to_string(CompatInput input) { return input == CompatInput::Mutual ? "mutual" : "topk"; }

namespace {

// TopK input: candidates ranked mutual first, then by ratio, distance and indices (a total order).
Correspondences ranked(std::vector<Candidate> c) {
  std::sort(c.begin(), c.end(), [](const Candidate& a, const Candidate& b) {
    if (a.mutual != b.mutual) return a.mutual;
    if (a.ratio != b.ratio) return a.ratio < b.ratio;
    if (a.match.descriptor_distance != b.match.descriptor_distance)
      return a.match.descriptor_distance < b.match.descriptor_distance;
    if (a.match.source != b.match.source) return a.match.source < b.match.source;
    return a.match.target < b.match.target;
  });
  return to_correspondences(c);
}

Correspondences ranked_candidates(const DescriptorMatrix& source, const DescriptorMatrix& target,
                                  const CandidateConfig& config, int threads) {
  return ranked(match_candidates(source, target, config, threads));
}

}  // namespace

Registrar::Registrar(RegistrarConfig config) : Registrar(std::move(config), nullptr) {}

Registrar::Registrar(RegistrarConfig config, std::shared_ptr<const ScnnModel> model)
    : config_(std::move(config)), model_(std::move(model)) {
  if (config_.num_keypoints < 0) throw InputError("num_keypoints must be >= 0");
  if (!(config_.ransac.inlier_threshold > 0.f)) throw InputError("RANSAC inlier threshold must be positive");
  if (!(config_.radius >= 0.f) || !std::isfinite(config_.radius))
    throw InputError("the support radius must be 0 (the model's) or a positive number of metres");
  if (config_.ransac.max_iterations <= 0) throw InputError("RANSAC iterations must be positive");
  if (!(config_.keypoint_voxel_size >= 0.f) || !std::isfinite(config_.keypoint_voxel_size))
    throw InputError("the keypoint voxel must be 0 (the full cloud) or a positive number of metres");
  if (config_.keypoint_voxel_min_points < 0)
    throw InputError("the keypoint voxel's minimum points must be >= 0 (0: from the cloud's density)");
  if (config_.fpfh.surface_min_points < 0)
    throw InputError("the FPFH surface voxel's minimum points must be >= 0 (0: from the cloud's density)");
  if (config_.estimator == EstimatorKind::Sc2 || config_.estimator == EstimatorKind::Both ||
      config_.estimator == EstimatorKind::All)
    check_compat_config(config_.compat, config_.ransac.inlier_threshold);
  if (config_.estimator == EstimatorKind::Mac || config_.estimator == EstimatorKind::All)
    check_mac_config(config_.mac, config_.ransac.inlier_threshold);
  if (config_.mac_verify_candidates < 0) throw InputError("MAC verification candidates: k must be >= 0");
  check_verify_config(config_.verify);
  check_free_space_config(config_.free_space);
  if (!(config_.trust.max_free_space_share >= 0.0 && config_.trust.max_free_space_share <= 1.0))
    throw InputError("trust rule: the largest free-space share must be in [0, 1]");
  if (config_.compat_input == CompatInput::TopK && config_.candidates.k < 1)
    throw InputError("SC2 top-k candidates: k must be >= 1");
  if (config_.descriptor != DescriptorKind::Scnn) {
    model_.reset();
  } else if (model_) {
    config_.model_path = model_->path();
  } else {
    model_ = load_model(config_);
    config_.model_path = model_->path();
  }
}

Registrar::~Registrar() = default;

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

Features Registrar::describe(const Points& cloud, std::uint64_t stream) const {
  if (cloud.size() < kMinCloudPoints)
    throw InputError("cloud has " + std::to_string(cloud.size()) + " points, need at least " +
                     std::to_string(kMinCloudPoints));
  Features f;
  Stopwatch watch;
  const std::uint64_t seed = mix_seed(config_.seed, stream);
  // FPFH samples keypoints on (and describes) its 5 cm surface (every voxel unless fpfh.surface_min_points says
  // otherwise); SCNN samples on its voxel copy without stray voxels (keypoint_voxel_size, R / 6; 0: the full
  // cloud) but always cuts patches from the full-resolution cloud. 1 = every voxel: the plain grid, no occupancy.
  const bool fpfh = config_.descriptor == DescriptorKind::Fpfh;
  const float voxel = fpfh ? config_.fpfh.voxel_size : config_.keypoint_voxel_size;
  const int min_points = fpfh ? config_.fpfh.surface_min_points : config_.keypoint_voxel_min_points;
  const Points downsampled = voxel <= 0.f      ? Points()
                             : min_points == 1 ? voxel_downsample(cloud, voxel)
                                               : voxel_downsample_surface(cloud, voxel, min_points).points;
  const Points& base = voxel > 0.f ? downsampled : cloud;
  f.times.downsample = watch.seconds();
  watch.reset();
  f.keypoints = gather(base, random_keypoint_indices(base.size(), config_.num_keypoints, mix_seed(seed, kKeypoints)));
  f.times.keypoints = watch.seconds();
  compute_descriptors(cloud, base, seed, f);
  add_verification_surface(cloud, config_, f);
  return f;
}

Points Registrar::verification_surface(const Points& cloud) const {
  return spherenet::verification_surface(cloud, config_.verify, config_.ransac.inlier_threshold);
}

Features Registrar::describe_at(const Points& cloud, Points keypoints, std::uint64_t stream) const {
  if (cloud.size() < kMinCloudPoints)
    throw InputError("cloud has " + std::to_string(cloud.size()) + " points, need at least " +
                     std::to_string(kMinCloudPoints));
  Features f;
  f.keypoints = std::move(keypoints);
  const bool fpfh = config_.descriptor == DescriptorKind::Fpfh;
  const Points surface =
      fpfh && config_.fpfh.voxel_size > 0.f ? voxel_downsample(cloud, config_.fpfh.voxel_size) : Points();
  compute_descriptors(cloud, fpfh && config_.fpfh.voxel_size > 0.f ? surface : cloud, mix_seed(config_.seed, stream),
                      f);
  add_verification_surface(cloud, config_, f);
  return f;
}

void Registrar::compute_descriptors(const Points& cloud, const Points& fpfh_surface, std::uint64_t seed,
                                    Features& f) const {
  Stopwatch watch;
  if (config_.descriptor == DescriptorKind::Fpfh) {
    f.descriptors = compute_fpfh(fpfh_surface, f.keypoints, config_.fpfh, config_.num_threads);
    f.times.fpfh = watch.seconds();
    return;
  }
  std::vector<float> grids;
  compute_spheroids(cloud, f.keypoints, spheroid_config(), mix_seed(seed, kPatches), grids, config_.num_threads);
  f.times.spheroids = watch.seconds();
  watch.reset();
  f.descriptors = model_->describe(grids.data(), static_cast<int>(f.keypoints.size()));
  f.times.network = watch.seconds();
}

RegistrationResult Registrar::align(const Features& source, const Features& target) const {
  RegistrationResult r;
  r.num_source_keypoints = static_cast<int>(source.keypoints.size());
  r.num_target_keypoints = static_cast<int>(target.keypoints.size());
  Stopwatch watch;
  const EstimatorKind kind = config_.estimator;
  // MAC verified over the top-k candidates (k <= 3, mutual input): one candidate pass gives both lists (its
  // mutual matches are match_descriptors' exactly; test_matching checks it), so a second pass is saved.
  const int vk = config_.mac_verify_candidates;
  const bool shared_pass = (kind == EstimatorKind::Mac || kind == EstimatorKind::All) && vk >= 1 && vk <= 3 &&
                           config_.compat_input == CompatInput::Mutual && config_.matcher.mutual;
  std::vector<Candidate> shared;
  if (shared_pass) {
    CandidateConfig cc;
    cc.k = vk;
    shared = match_candidates(source.descriptors, target.descriptors, cc, config_.num_threads, &r.correspondences);
  } else {
    r.correspondences = match_descriptors(source.descriptors, target.descriptors, config_.matcher, config_.num_threads);
  }
  r.num_correspondences = static_cast<int>(r.correspondences.size());
  r.times.matching = watch.seconds();
  const float threshold = config_.ransac.inlier_threshold;
  r.estimator_requested = kind;
  const bool verify = config_.verify.top_k > 0;
  // The free-space re-ranking runs where the surface-overlap verification does not (street scale has it).
  const bool free_space = !verify && config_.free_space.top_k > 0;
  const int keep = verify ? config_.verify.top_k : free_space ? config_.free_space.top_k : 0;
  const bool run_sc2 = kind == EstimatorKind::Sc2 || kind == EstimatorKind::Both || kind == EstimatorKind::All;
  const bool run_mac = kind == EstimatorKind::Mac || kind == EstimatorKind::All;
  // TopK input: the graph estimators' candidates (one matching pass shared by SC2 and MAC).
  Correspondences topk;
  if ((run_sc2 || run_mac) && config_.compat_input == CompatInput::TopK) {
    watch.reset();
    topk = ranked_candidates(source.descriptors, target.descriptors, config_.candidates, config_.num_threads);
    r.times.matching += watch.seconds();
  }
  const bool use_topk = config_.compat_input == CompatInput::TopK;
  CompatResult sc2;
  if (run_sc2) {
    CompatConfig cc = config_.compat;
    cc.keep_hypotheses = keep;
    watch.reset();
    if (use_topk) {
      cc.rank_by_distance = false;
      // Graph from the candidates, verification over the registration's correspondences (as RANSAC's).
      sc2 = estimate_rigid_compat(source.keypoints, target.keypoints, topk, r.correspondences, threshold, cc,
                                  config_.num_threads);
    } else {
      sc2 = estimate_rigid_compat(source.keypoints, target.keypoints, r.correspondences, threshold, cc,
                                  config_.num_threads);
    }
    r.times.sc2 = watch.seconds();
    r.sc2_hypotheses = sc2.num_hypotheses;
    r.sc2_candidates = sc2.num_candidates;
    if (sc2.converged) r.sc2_verified_inliers = static_cast<int>(sc2.inliers.size());
  }
  MacResult mac;
  Correspondences support;  // MAC's optional verification list
  // The free-space re-ranking's support list: what the requested estimator verified over (MAC's top-k
  // candidates, else the mutual matches).
  const Correspondences* support_list = &r.correspondences;
  if (run_mac) {
    MacConfig mc = config_.mac;
    mc.keep_hypotheses = keep;
    if (use_topk) mc.rank_by_distance = false;
    // Optional verification list: the top-k candidates of both directions (the top-k input's when the same k).
    if (shared_pass) {
      watch.reset();
      support = ranked(std::move(shared));
      r.times.matching += watch.seconds();
    } else if (vk > 0 && !(use_topk && config_.candidates.k == vk)) {
      watch.reset();
      CandidateConfig cc;
      cc.k = vk;
      support = ranked_candidates(source.descriptors, target.descriptors, cc, config_.num_threads);
      r.times.matching += watch.seconds();
    }
    const Correspondences& verification = vk <= 0 ? r.correspondences : support.empty() ? topk : support;
    if (kind == EstimatorKind::Mac) support_list = &verification;
    watch.reset();
    mac = estimate_rigid_mac(source.keypoints, target.keypoints, use_topk ? topk : r.correspondences, verification,
                             threshold, mc, config_.num_threads);
    if (vk > 0 && mac.converged) {  // the result speaks about the mutual matches, as every estimator's does
      mac.inliers =
          registration_inliers(source.keypoints, target.keypoints, r.correspondences, mac.T_target_source, threshold);
      if (mac.inliers.size() < 3) mac.converged = false;
    }
    r.times.mac = watch.seconds();
    r.mac_candidates = mac.num_candidates;
    r.mac_cliques = mac.num_cliques;
    r.mac_hypotheses = mac.num_hypotheses;
    if (mac.converged) r.mac_verified_inliers = static_cast<int>(mac.inliers.size());
  }
  RansacResult sac;
  r.estimator_fallback =
      (kind == EstimatorKind::Sc2 && !sc2.converged) || (kind == EstimatorKind::Mac && !mac.converged);
  if ((kind != EstimatorKind::Sc2 && kind != EstimatorKind::Mac) || r.estimator_fallback) {
    watch.reset();
    RansacConfig rc = config_.ransac;
    rc.keep_hypotheses = keep;
    sac = estimate_rigid_ransac(source.keypoints, target.keypoints, r.correspondences, rc,
                                mix_seed(config_.seed, kRansac));
    r.times.ransac = watch.seconds();
    r.ransac_iterations = sac.iterations;
  }
  // Both / All: the final transforms compared by one count (PCL's, as SC2's and MAC's inliers already are).
  const bool compare = kind == EstimatorKind::Both || kind == EstimatorKind::All;
  if (compare && sac.converged)
    r.ransac_verified_inliers = static_cast<int>(
        registration_inliers(source.keypoints, target.keypoints, r.correspondences, sac.T_target_source, threshold)
            .size());
  // The kept estimator: the requested one, or for Both / All the most inliers (ties: RANSAC, then SC2, MAC).
  EstimatorKind use = EstimatorKind::Ransac;
  bool found = sac.converged;
  if (kind == EstimatorKind::Sc2 && sc2.converged) use = EstimatorKind::Sc2, found = true;
  if (kind == EstimatorKind::Mac && mac.converged) use = EstimatorKind::Mac, found = true;
  if (compare) {
    int best = sac.converged ? r.ransac_verified_inliers : -1;
    if (sc2.converged && r.sc2_verified_inliers > best) use = EstimatorKind::Sc2, best = r.sc2_verified_inliers;
    if (mac.converged && r.mac_verified_inliers > best) use = EstimatorKind::Mac, best = r.mac_verified_inliers;
    found = best >= 0;
  }
  r.estimator = use;
  r.converged = found;
  if (r.converged) {
    r.T_target_source = use == EstimatorKind::Sc2   ? sc2.T_target_source
                        : use == EstimatorKind::Mac ? mac.T_target_source
                                                    : sac.T_target_source;
    r.inliers = use == EstimatorKind::Sc2 ? sc2.inliers : use == EstimatorKind::Mac ? mac.inliers : sac.inliers;
    r.num_inliers = static_cast<int>(r.inliers.size());
    r.inlier_ratio = r.num_correspondences > 0 ? static_cast<double>(r.num_inliers) / r.num_correspondences : 0.0;
  }
  if (verify) verify_by_overlap(source, target, sac, sc2, mac, config_.verify, threshold, config_.num_threads, r);
  if (free_space)
    rerank_by_free_space(source, target, sac, sc2, mac, *support_list, config_.free_space, threshold,
                         config_.verify.refine_rounds, r);
  if (config_.polish_at_trust_distance) polish_at_trust_distance(source.keypoints, target.keypoints, config_, r);
  judge_trust(source.keypoints, target.keypoints, config_.trust, r);
  return r;
}

RegistrationResult Registrar::align(const Points& source, const Points& target) const {
  return align_clouds(source, Eigen::Vector3f::Zero(), target, Eigen::Vector3f::Zero());
}

RegistrationResult Registrar::align_clouds(const Points& source, const Eigen::Vector3f& source_viewpoint,
                                           const Points& target, const Eigen::Vector3f& target_viewpoint) const {
  Features src = describe(source, 0);
  Features tgt = describe(target, 1);
  src.viewpoint = source_viewpoint;
  tgt.viewpoint = target_viewpoint;
  RegistrationResult r = align(src, tgt);
  r.times.source = src.times;
  r.times.target = tgt.times;
  if (config_.refine_icp && r.converged) {
    Stopwatch watch;
    const IcpResult icp = refine_icp(source, target, r.T_target_source, config_.icp);
    if (icp.converged) {
      r.T_target_source = icp.T_target_source;
      r.icp_refined = true;
      r.icp_fitness = icp.fitness;
      r.icp_rmse = icp.rmse;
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
  // The estimate maps (source - o_s) to (target - o_t), so in the original frames
  // T = translate(o_t) T' translate(-o_s): rotation unchanged, t = t' + o_t - R o_s (in double).
  const Eigen::Matrix3d R = r.T_target_source.topLeftCorner<3, 3>();
  r.T_target_source.topRightCorner<3, 1>() += target_offset - R * source_offset;
  return r;
}

RegistrationResult Registrar::align(const PointsD& source, const PointsD& target) const {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : target) centroid += p;
  if (!target.empty()) centroid /= static_cast<double>(target.size());
  // Whole metres: the same pair shifted by whole metres gets exactly the same float coordinates.
  const Eigen::Vector3d offset = centroid.array().round().matrix();
  return align(to_float(source, offset), offset, to_float(target, offset), offset);
}

}  // namespace spherenet
