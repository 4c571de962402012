// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/eval/benchmark.hpp>
#include <spherenet/features/fpfh.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/keypoints.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/icp.hpp>
#include <spherenet/util/random.hpp>
#include <spherenet/util/timer.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

namespace fs = std::filesystem;

namespace spherenet::eval {

namespace {

// Stable across runs and platforms (std::hash is not guaranteed to be).
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// Distinct random streams of one fragment.
enum : std::uint64_t { kStreamDescribe = 1, kStreamNoise = 2, kStreamRotation = 3, kStreamSubset = 4 };

std::uint64_t fragment_seed(std::uint64_t seed, const std::string& scene, int id, std::uint64_t stream) {
  return mix_seed(mix_seed(mix_seed(seed, fnv1a(scene)), std::uint64_t(id)), stream);
}

// ------------------------------------------------------------------ progress bar
class Progress {
 public:
  Progress(int total, bool enabled) : total_(total), enabled_(enabled && total > 0), tty_(::isatty(2)) {}
  void step(const std::string& what) {
    ++done_;
    if (!enabled_) return;
    // Into a log file: one line per ~5% instead of carriage-return redraws.
    if (!tty_ && done_ != total_ && done_ * 20 / total_ == (done_ - 1) * 20 / total_) return;
    const double el = watch_.seconds();
    const double eta = done_ > 0 ? el / done_ * (total_ - done_) : 0;
    const int width = 30, fill = total_ ? width * done_ / total_ : width;
    std::fprintf(stderr, "%s[%s%s] %d/%d pairs  %-32.32s  elapsed %s  ETA %s ", tty_ ? "\r" : "",
                 std::string(fill, '=').c_str(), std::string(width - fill, ' ').c_str(), done_, total_, what.c_str(),
                 clock(el).c_str(), clock(eta).c_str());
    if (done_ == total_ || !tty_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  static std::string clock(double s) {
    char buf[32];
    const long t = std::lround(s);  // s >= 0: the same as long(s + 0.5)
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
    return buf;
  }
  int total_, done_ = 0;
  bool enabled_, tty_;
  Stopwatch watch_;
};

// ------------------------------------------------------------------ descriptor cache on disk
struct CachedFeatures {
  Features features;
  double seconds = 0;  ///< describe time when it was computed
};

constexpr char kCacheMagic[8] = {'S', 'N', 'F', 'E', 'A', 'T', '0', '1'};

bool read_cache(const fs::path& file, const std::string& key, CachedFeatures& out) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  char magic[8];
  std::uint64_t klen = 0;
  in.read(magic, 8);
  in.read(reinterpret_cast<char*>(&klen), 8);
  if (!in || std::string(magic, 8) != std::string(kCacheMagic, 8) || klen > 1 << 20) return false;
  std::string stored(klen, '\0');
  in.read(stored.data(), std::streamsize(klen));
  if (stored != key) return false;  // hash collision or stale file: recompute
  std::int64_t n = 0, dim = 0;
  in.read(reinterpret_cast<char*>(&n), 8);
  in.read(reinterpret_cast<char*>(&dim), 8);
  in.read(reinterpret_cast<char*>(&out.seconds), 8);
  if (!in || n < 0 || dim < 0 || n > 100000000 || dim > 100000) return false;
  out.features.keypoints.resize(std::size_t(n));
  for (auto& p : out.features.keypoints) in.read(reinterpret_cast<char*>(p.data()), 12);
  out.features.descriptors.resize(n, dim);
  in.read(reinterpret_cast<char*>(out.features.descriptors.data()), std::streamsize(n * dim * 4));
  return bool(in);
}

void write_cache(const fs::path& file, const std::string& key, const CachedFeatures& c) {
  fs::create_directories(file.parent_path());
  const fs::path tmp = file.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError("cannot write descriptor cache " + tmp.string());
    const std::uint64_t klen = key.size();
    const std::int64_t n = std::int64_t(c.features.keypoints.size()), dim = c.features.descriptors.cols();
    out.write(kCacheMagic, 8);
    out.write(reinterpret_cast<const char*>(&klen), 8);
    out.write(key.data(), std::streamsize(klen));
    out.write(reinterpret_cast<const char*>(&n), 8);
    out.write(reinterpret_cast<const char*>(&dim), 8);
    out.write(reinterpret_cast<const char*>(&c.seconds), 8);
    for (const auto& p : c.features.keypoints) out.write(reinterpret_cast<const char*>(p.data()), 12);
    out.write(reinterpret_cast<const char*>(c.features.descriptors.data()), std::streamsize(n * dim * 4));
  }
  fs::rename(tmp, file);  // atomic: a crashed run never leaves a half-written entry
}

// ------------------------------------------------------------------ one run setting
struct Setting {
  MethodSpec method;
  int keypoints = 0;
  NoiseConfig noise;
};

// Loads, perturbs (noise, then rotation) and describes fragments on demand, with caching.
class FragmentDescriber {
 public:
  FragmentDescriber(const BenchmarkConfig& cfg, const Setting& s, const Registrar& reg, std::string method_key)
      : cfg_(cfg), s_(s), reg_(reg), method_key_(std::move(method_key)) {}

  const CachedFeatures& get(const Fragment& f, RunResult& stats) {
    const auto key = std::make_pair(f.scene, f.id);
    auto it = memory_.find(key);
    if (it != memory_.end()) return *it->second;
    auto entry = std::make_unique<CachedFeatures>();
    const std::string ckey = cache_key(f);
    fs::path file;
    bool hit = false;
    if (!cfg_.cache_dir.empty()) {
      char hex[17];
      std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(fnv1a(ckey)));
      file = fs::path(cfg_.cache_dir) / (std::string(hex) + ".feat");
      hit = read_cache(file, ckey, *entry);
    }
    if (hit) {
      ++stats.fragments_from_cache;
    } else {
      const Points cloud = load_input(f);
      const std::uint64_t seed = fragment_seed(cfg_.seed, f.scene, f.id, kStreamDescribe);
      if (cfg_.official_keypoints) {
        Points kp = official_keypoints(f, cloud);
        Stopwatch w;
        entry->features = reg_.describe_at(cloud, std::move(kp), seed);
        entry->seconds = w.seconds();
      } else {
        Stopwatch w;
        entry->features = reg_.describe(cloud, seed);
        entry->seconds = w.seconds();
      }
      if (!file.empty()) write_cache(file, ckey, *entry);
    }
    // The verify stage and the verdict need the fragment's surfaces, which the descriptor cache does not hold.
    if (entry->features.evidence_surface.empty()) reg_.add_surfaces(load_input(f), entry->features);
    stats.seconds_describe += entry->seconds;  // cache hits report the time it took when computed
    ++stats.fragments_described;
    return *(memory_[key] = std::move(entry));
  }

  /// The cloud exactly as every method sees it: noise on the whole cloud, then the SO(3) rotation.
  Points load_input(const Fragment& f) const {
    Points cloud = load_cloud(f.path, 10).points;
    if (s_.noise.type != NoiseType::None)
      cloud = apply_noise(cloud, s_.noise, fragment_seed(cfg_.seed, f.scene, f.id, kStreamNoise), f.origin);
    if (cfg_.rotated) cloud = rotate_points(cloud, rotation(f));
    return cloud;
  }

  Eigen::Matrix3d rotation(const Fragment& f) const {
    return cfg_.rotated ? random_rotation(fragment_seed(cfg_.seed, f.scene, f.id, kStreamRotation))
                        : Eigen::Matrix3d::Identity();
  }

  /// The fragment's official keypoints in the cloud every method sees, a seeded subset when the file has
  /// more than the requested count. Index files pick points of `input` (the noisy, rotated cloud: noise
  /// comes before anything else); position files (.bin) are rotated with the cloud.
  Points official_keypoints(const Fragment& f, const Points& input) const {
    if (f.keypoints_path.empty()) throw InputError("no official keypoint file for " + f.path);
    const bool positions = fs::path(f.keypoints_path).extension() == ".bin";
    Points kp = read_keypoint_file(f.keypoints_path, input);
    if (positions && cfg_.rotated) kp = rotate_points(kp, rotation(f));
    if (int(kp.size()) > s_.keypoints)
      kp = gather(
          kp, random_keypoint_indices(kp.size(), s_.keypoints, fragment_seed(cfg_.seed, f.scene, f.id, kStreamSubset)));
    return kp;
  }

  void forget_scene(const std::string& scene) {
    for (auto it = memory_.begin(); it != memory_.end();)
      it = it->first.first == scene ? memory_.erase(it) : std::next(it);
  }

 private:
  std::string cache_key(const Fragment& f) const {
    std::ostringstream k;
    k << "v1|" << f.path << "|" << method_key_ << "|kp=" << s_.keypoints << "|seed=" << cfg_.seed << "|"
      << s_.noise.label() << "|rot=" << cfg_.rotated
      << "|kpfile=" << (cfg_.official_keypoints ? f.keypoints_path : std::string("random"));
    return k.str();
  }
  const BenchmarkConfig& cfg_;
  const Setting& s_;
  const Registrar& reg_;
  std::string method_key_;
  std::map<std::pair<std::string, int>, std::unique_ptr<CachedFeatures>> memory_;
};

// Everything that changes a descriptor goes into the cache key.
std::string method_key(const MethodSpec& m, const RegistrarConfig& rc) {
  std::ostringstream k;
  k << to_string(m.kind);
  if (m.kind == DescriptorKind::Fpfh) {
    k << "|v=" << rc.fpfh.voxel_size << "|n=" << rc.fpfh.normal_radius_factor << "|f=" << rc.fpfh.feature_radius_factor;
    if (rc.fpfh.surface_min_points != 1) k << "|vmin=" << rc.fpfh.surface_min_points;  // absent: older caches stay
  } else {
    const std::string path = m.model_path.empty() ? default_model_path() : m.model_path;
    std::error_code ec;
    k << "|model=" << fs::absolute(path).string() << "|size=" << fs::file_size(path, ec)
      << "|mtime=" << (ec ? 0 : fs::last_write_time(path, ec).time_since_epoch().count())
      << "|vox=" << rc.keypoint_voxel_size << "|bf16=" << rc.inference.bf16
      << "|engine=" << to_string(rc.inference.engine);
    // every voxel (1) was the only rule before the stray filter: absent then, so those caches stay valid
    if (rc.keypoint_voxel_size > 0.f && rc.keypoint_voxel_min_points != 1)
      k << "|vmin=" << rc.keypoint_voxel_min_points;
    if (rc.radius > 0.f) k << "|R=" << rc.radius;  // absent for the model's own R, so older caches stay valid
    if (rc.front_end == FrontEnd::Fast) k << "|front_end=fast";  // likewise absent for the reference
  }
  return k.str();
}

std::vector<Dataset> load_datasets(const BenchmarkConfig& cfg) {
  std::vector<Dataset> out;
  switch (cfg.dataset_type) {
    case DatasetType::ThreeDMatch:
      if (cfg.benchmarks.empty()) throw InputError("no benchmark selected");
      for (const auto& b : cfg.benchmarks)
        out.push_back(load_3dmatch(cfg.dataset_dir, b, cfg.scenes, cfg.gt_dir, cfg.keypoints_dir));
      break;
    case DatasetType::Eth: out.push_back(load_eth(cfg.dataset_dir, cfg.scenes)); break;
    case DatasetType::Kitti: out.push_back(load_kitti(cfg.dataset_dir, cfg.kitti_sequences)); break;
  }
  if (cfg.max_pairs > 0)
    for (auto& d : out)
      if (int(d.pairs.size()) > cfg.max_pairs) d.pairs.resize(std::size_t(cfg.max_pairs));
  return out;
}

// KITTI's pose files are not accurate enough for a 2 m / 5 deg criterion on their own; the protocol
// refines each GT by ICP on the two scans (as FCGF does: 5 cm voxels, 0.2 m gate; here point-to-plane).
// The gate is kept small so that the non-overlapping parts of two scans 10 m apart cannot pull the pose.
void refine_kitti_gt(std::vector<Dataset>& datasets) {
  IcpConfig icp;
  icp.voxel_size = 0.05f;
  icp.max_correspondence_distance = 0.2f;
  icp.max_iterations = 100;
  icp.fine_stage = false;  // the protocol's one gate
  for (auto& d : datasets)
    for (auto& p : d.pairs) {
      const int a = d.fragment_index(p.scene, p.source), b = d.fragment_index(p.scene, p.target);
      if (a < 0 || b < 0 || !d.fragments[a].exists || !d.fragments[b].exists) continue;
      const IcpResult r =
          refine_icp(load_cloud(d.fragments[a].path).points, load_cloud(d.fragments[b].path).points, p.T_gt, icp);
      if (r.converged) p.T_gt = r.T_target_source;
    }
}

std::vector<double> curve(const std::vector<PairMetrics>& pairs, const std::vector<double>& xs, bool over_tau1,
                          const MetricThresholds& th) {
  std::vector<const PairMetrics*> ptrs;
  ptrs.reserve(pairs.size());
  for (const auto& p : pairs) ptrs.push_back(&p);
  std::vector<double> out;
  out.reserve(xs.size());
  for (double x : xs) out.push_back(over_tau1 ? fmr_at(ptrs, x, th.inlier_ratio) : fmr_at(ptrs, th.inlier_distance, x));
  return out;
}

// ------------------------------------------------------------------ the steps of run_benchmark

std::string pair_text(const Dataset& d, const GtPair& p) {
  return d.name + " " + p.scene + " " + std::to_string(p.target) + " " + std::to_string(p.source);
}

bool has_official_keypoints(const Fragment& f) { return !f.keypoints_path.empty(); }

// Skip reasons, as they appear in pairs.csv and summary.md.
const char* const kFragmentMissing = "fragment file missing";
const char* const kNoKeypointFile = "no official keypoint file";

// Why a pair cannot be evaluated ("" if it can). Such pairs stay in the results as failures.
std::string skip_reason(const BenchmarkConfig& cfg, const Dataset& d, const GtPair& p) {
  const int si = d.fragment_index(p.scene, p.source), ti = d.fragment_index(p.scene, p.target);
  if (si < 0 || ti < 0 || !d.fragments[si].exists || !d.fragments[ti].exists) return kFragmentMissing;
  if (cfg.official_keypoints && (!has_official_keypoints(d.fragments[si]) || !has_official_keypoints(d.fragments[ti])))
    return kNoKeypointFile;
  return "";
}

// The dataset's notes and the pairs that will not be evaluated, for summary.md / summary.json.
void note_dataset(const BenchmarkConfig& cfg, const Dataset& d, BenchmarkReport& report) {
  for (const auto& n : d.notes) report.notes.push_back(d.name + ": " + n);
  for (const GtPair* p : d.missing_pairs()) report.missing_pairs.push_back(pair_text(d, *p) + ": " + kFragmentMissing);
  const bool have_kp = std::any_of(d.fragments.begin(), d.fragments.end(), has_official_keypoints);
  if (have_kp && !cfg.official_keypoints)
    report.notes.push_back(d.name +
                           ": official keypoint files found but not used (random keypoints as "
                           "SphereNet1; pass --official-keypoints to use them)");
  if (!cfg.official_keypoints) return;
  report.notes.push_back(d.name +
                         ": descriptors at the official keypoints (seeded subset if --keypoints is "
                         "smaller than a file)");
  // Pairs with a missing fragment are listed above already.
  for (const auto& p : d.pairs)
    if (skip_reason(cfg, d, p) == kNoKeypointFile)
      report.missing_pairs.push_back(pair_text(d, p) + ": " + kNoKeypointFile);
}

// One noise setting per level of the sweep, or the type's default intensity without a sweep.
std::vector<NoiseConfig> noise_settings(const BenchmarkConfig& cfg) {
  if (cfg.noise_type == NoiseType::None || cfg.noise_levels.empty()) return {NoiseConfig{cfg.noise_type}};
  std::vector<NoiseConfig> out;
  for (double level : cfg.noise_levels) out.push_back(NoiseConfig{cfg.noise_type, level});
  return out;
}

RegistrarConfig registrar_config(const BenchmarkConfig& cfg, const MethodSpec& method, int keypoints) {
  RegistrarConfig rc = cfg.registrar;
  rc.descriptor = method.kind;
  rc.model_path = method.model_path;
  rc.num_keypoints = keypoints;
  rc.seed = cfg.seed;
  rc.num_threads = cfg.threads;
  return rc;
}

// Scenes in first-seen order across benchmarks, so each scene's fragments are described once and
// then freed (the full 3DMatch at 5000 keypoints would not fit otherwise).
std::vector<std::string> scenes_in_order(const std::vector<Dataset>& datasets) {
  std::vector<std::string> scenes;
  for (const auto& d : datasets)
    for (const auto& p : d.pairs)
      if (std::find(scenes.begin(), scenes.end(), p.scene) == scenes.end()) scenes.push_back(p.scene);
  return scenes;
}

std::size_t pairs_per_setting(const std::vector<Dataset>& datasets) {
  std::size_t n = 0;
  for (const auto& d : datasets) n += d.pairs.size();
  return n;
}

// What every setting of the grid shares: the configuration, the datasets (pairs, GT) and their scenes.
struct Grid {
  const BenchmarkConfig& cfg;
  const std::vector<Dataset>& datasets;
  std::vector<std::string> scenes;
  Progress& progress;
};

// One setting on one benchmark, before any pair.
RunResult empty_run(const Setting& s, bool rotated, const std::string& benchmark) {
  RunResult run;
  run.method = s.method.label;
  run.keypoints = s.keypoints;
  run.noise = s.noise;
  run.rotated = rotated;
  run.benchmark = benchmark;
  return run;
}

PairMetrics pair_header(const GtPair& p) {
  PairMetrics pm;
  pm.scene = p.scene;
  pm.i = p.target;
  pm.j = p.source;
  pm.num_fragments = p.num_fragments;
  pm.consecutive = p.consecutive();
  pm.has_info = p.has_info;
  pm.overlap = p.overlap;
  return pm;
}

// Describes the pair's fragments (or takes them from the cache), aligns source onto target and scores
// the estimate against the GT. Describe statistics go to `run`, the benchmark that first needs a fragment.
PairMetrics evaluate_pair(const Grid& g, const Dataset& d, const GtPair& p, const Registrar& registrar,
                          FragmentDescriber& describer, RunResult& run) {
  PairMetrics pm = pair_header(p);
  pm.skip_reason = skip_reason(g.cfg, d, p);
  if (!pm.skip_reason.empty()) return pm;
  const Fragment& source = d.fragments[d.fragment_index(p.scene, p.source)];
  const Fragment& target = d.fragments[d.fragment_index(p.scene, p.target)];
  const CachedFeatures& src = describer.get(source, run);
  const CachedFeatures& tgt = describer.get(target, run);
  Stopwatch w;
  // The keypoint rounds on prefixes of the cached features (one round when keypoint_rounds is empty).
  const RegistrationResult r = registrar.align_rounds(src.features, tgt.features);
  pm.seconds_align = w.seconds();
  pm.seconds_match = r.times.matching;
  // The estimation, whichever estimators ran, and the verify stage.
  pm.seconds_ransac = r.times.ransac + r.times.mac + r.times.verify;
  if (r.diagnostics.estimator == "mac") ++run.mac_wins;
  if (r.diagnostics.estimator_fallback) ++run.fallbacks;
  // Rotated benchmark: GT and Info follow the per-fragment rotations (identity otherwise).
  Eigen::Matrix4d T_gt = p.T_gt;
  Matrix6d info = p.info;
  if (g.cfg.rotated) rotate_gt(describer.rotation(source), describer.rotation(target), T_gt, info);
  score_pair(pm, src.features.keypoints, tgt.features.keypoints, r.correspondences, r.converged, r.T_target_source,
             T_gt, p.has_info ? &info : nullptr, g.cfg.thresholds);
  pm.ransac_inliers = r.num_inliers;
  pm.ransac_inlier_ratio = r.inlier_ratio;
  pm.trusted = r.trusted;
  pm.confidence = r.confidence;
  pm.keypoints_used = r.diagnostics.num_source_keypoints;
  pm.trust_inliers = r.diagnostics.trust.inliers;
  pm.inlier_spread = r.diagnostics.trust.spread;
  pm.free_space_share = r.diagnostics.verification.free_space_share;
  if (r.converged)
    pm.confidence_features = confidence_features(r.diagnostics.trust, registrar.config().trust.inlier_distance);
  return pm;
}

// Metrics, FMR curves and mean timings of a run whose pairs are all in.
void summarise_run(const BenchmarkConfig& cfg, RunResult& run) {
  run.summary = summarize_by_scene(run.pairs, cfg.thresholds);
  run.fmr_vs_tau1 = curve(run.pairs, cfg.tau1_curve, true, cfg.thresholds);
  run.fmr_vs_tau2 = curve(run.pairs, cfg.tau2_curve, false, cfg.thresholds);
  int evaluated = 0;
  for (const auto& p : run.pairs) {
    if (!p.evaluated) continue;
    run.seconds_match += p.seconds_match;
    run.seconds_ransac += p.seconds_ransac;
    ++evaluated;
  }
  if (evaluated) run.seconds_match /= evaluated, run.seconds_ransac /= evaluated;
  if (run.fragments_described) run.seconds_describe /= run.fragments_described;
}

// One setting on every benchmark, one run per benchmark. Scene by scene (not benchmark by benchmark), so
// that 3DMatch and 3DLoMatch share a scene's descriptors and they are freed before the next scene.
std::vector<RunResult> run_setting(const Grid& g, const Setting& s, const Registrar& registrar,
                                   const std::string& method_key) {
  FragmentDescriber describer(g.cfg, s, registrar, method_key);
  std::vector<RunResult> runs;
  for (const auto& d : g.datasets) runs.push_back(empty_run(s, g.cfg.rotated, d.name));
  for (auto& run : runs) run.estimator = to_string(registrar.config().estimator);
  const std::string progress_text = s.method.label + " kp" + std::to_string(s.keypoints) + " ";
  for (const auto& scene : g.scenes) {
    for (std::size_t b = 0; b < g.datasets.size(); ++b)
      for (const auto& p : g.datasets[b].pairs) {
        if (p.scene != scene) continue;
        runs[b].pairs.push_back(evaluate_pair(g, g.datasets[b], p, registrar, describer, runs[b]));
        g.progress.step(progress_text + scene);
      }
    describer.forget_scene(scene);
  }
  for (auto& run : runs) summarise_run(g.cfg, run);
  return runs;
}

}  // namespace

DatasetType parse_dataset_type(const std::string& name) {
  if (name == "3dmatch") return DatasetType::ThreeDMatch;
  if (name == "eth") return DatasetType::Eth;
  if (name == "kitti") return DatasetType::Kitti;
  throw InputError("unknown dataset type '" + name + "' (3dmatch, eth, kitti)");
}

std::string to_string(DatasetType type) {
  switch (type) {
    case DatasetType::ThreeDMatch: return "3dmatch";
    case DatasetType::Eth: return "eth";
    case DatasetType::Kitti: return "kitti";
  }
  return "?";
}

MethodSpec parse_method(const std::string& text) {
  MethodSpec m;
  const auto colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  if (kind == "fpfh" && colon == std::string::npos) {
    m.kind = DescriptorKind::Fpfh;
    m.label = "fpfh";
    return m;
  }
  if (kind != "scnn") throw InputError("unknown method '" + text + "' (fpfh, scnn or scnn:<model.pt>)");
  m.kind = DescriptorKind::Scnn;
  m.label = "scnn";
  if (colon != std::string::npos) {
    m.model_path = text.substr(colon + 1);
    if (m.model_path.empty() || !fs::exists(m.model_path))
      throw InputError("model file not found: '" + m.model_path + "'");
    m.label = "scnn:" + fs::path(m.model_path).stem().string();
  }
  return m;
}

void check_config(const BenchmarkConfig& cfg) {
  if (cfg.methods.empty()) throw InputError("no method selected");
  if (cfg.keypoints.empty()) throw InputError("no keypoint count selected");
  for (int k : cfg.keypoints)
    if (k <= 0) throw InputError("keypoint counts must be positive");
  if (cfg.max_pairs < 0) throw InputError("max_pairs must be >= 0");
  // Written as !(x > 0) so that NaN fails too.
  const MetricThresholds& th = cfg.thresholds;
  if (!(th.inlier_distance > 0) || !std::isfinite(th.inlier_distance))
    throw InputError("tau1 (inlier distance) must be a positive number");
  if (!(th.inlier_ratio >= 0 && th.inlier_ratio < 1)) throw InputError("tau2 (inlier ratio) must be in [0, 1)");
  for (double level : cfg.noise_levels) {
    if (!(level >= 0) || !std::isfinite(level)) throw InputError("noise levels must be finite and >= 0");
    if (cfg.noise_type == NoiseType::Outliers && level > 1)
      throw InputError("noise 3 levels are ratios of the points: at most 1");
  }
}

namespace {

bool runs_method(const BenchmarkConfig& cfg, DescriptorKind kind) {
  return std::any_of(cfg.methods.begin(), cfg.methods.end(), [&](const MethodSpec& m) { return m.kind == kind; });
}

// The settings the reports have no column for: the scale, the SCNN keypoint copy, FPFH's surface rule.
void note_describe_settings(const BenchmarkConfig& cfg, BenchmarkReport& report) {
  const RegistrarConfig& reg = cfg.registrar;
  if (reg.radius > 0.f)
    report.notes.push_back("scale: support radius R = " + std::to_string(reg.radius) +
                           " m for every method (inlier threshold " + std::to_string(reg.ransac.inlier_threshold) +
                           " m, FPFH voxel " + std::to_string(reg.fpfh.voxel_size) + " m)");
  if (reg.fpfh.surface_min_points != 1 && runs_method(cfg, DescriptorKind::Fpfh))
    report.notes.push_back("FPFH surface: voxels of " +
                           (reg.fpfh.surface_min_points > 0
                                ? ">= " + std::to_string(reg.fpfh.surface_min_points) + " points"
                                : std::string("stray points left out (min points from the cloud's density)")));
  if (!runs_method(cfg, DescriptorKind::Scnn)) return;
  if (reg.keypoint_voxel_size <= 0.f) {
    report.notes.push_back("SCNN keypoints: from the full cloud");
    return;
  }
  report.notes.push_back("SCNN keypoints: from a " + std::to_string(reg.keypoint_voxel_size) +
                         " m voxel copy of each cloud (" +
                         (reg.keypoint_voxel_min_points > 0
                              ? "voxels of >= " + std::to_string(reg.keypoint_voxel_min_points) + " points"
                              : std::string("without stray-point voxels: min points from the cloud's density")) +
                         "), patches from the full cloud");
}

std::string estimator_note(const RegistrarConfig& reg) {
  std::string note = "estimator: " + to_string(reg.estimator);
  if (reg.estimator == EstimatorKind::Mac) {
    const MacConfig& m = reg.mac;
    note += " (cap " + std::to_string(m.max_candidates) + ", tau ratio " + std::to_string(m.compatibility_ratio) +
            ", min common " + std::to_string(m.min_common) + ", calls per node " +
            std::to_string(m.max_calls_per_node) +
            (m.max_work_per_node > 0 ? ", work per node " + std::to_string(m.max_work_per_node) : std::string()) +
            ", hypotheses " + std::to_string(m.max_hypotheses) +
            (reg.mac_verify_candidates > 0 ? ", verified over the top-" + std::to_string(reg.mac_verify_candidates) +
                                                 " candidates (prescreen share " + std::to_string(m.prescreen_share) +
                                                 ", verified cap " + std::to_string(m.max_verified) + ")"
                                           : std::string()) +
            "; RANSAC fallback)";
  }
  return note;
}

// The estimation and verification settings, and per run how often MAC's hypothesis was kept.
void note_estimate_settings(const BenchmarkConfig& cfg, BenchmarkReport& report) {
  const RegistrarConfig& reg = cfg.registrar;
  if (reg.verify.top_k > 0)
    report.notes.push_back("cloud-level verification: top " + std::to_string(reg.verify.top_k) +
                           " distinct hypotheses by surface overlap (distance ratio " +
                           std::to_string(reg.verify.distance_ratio) + ", min variation " +
                           std::to_string(reg.verify.min_variation) + ", min inlier share " +
                           std::to_string(reg.verify.min_inlier_share) + ", score: overlap x inliers)");
  else if (reg.free_space.top_k > 0)
    report.notes.push_back("free-space re-ranking of the best " + std::to_string(reg.free_space.top_k) +
                           " hypotheses (each fragment's sensor at its frame origin; fragments of >= " +
                           std::to_string(reg.free_space.min_keypoints) + " keypoints; margin " +
                           std::to_string(reg.free_space.margin_ratio) + " x the inlier threshold, power " +
                           std::to_string(reg.free_space.power) + ")");
  if (reg.polish_at_trust_distance && reg.trust.inlier_distance < reg.ransac.inlier_threshold)
    report.notes.push_back("poses refit on the matches within the trust distance " +
                           std::to_string(reg.trust.inlier_distance) + " m (looser than the inlier threshold " +
                           std::to_string(reg.ransac.inlier_threshold) +
                           " m) when >= " + std::to_string(reg.trust.min_inliers) + " of them");
  report.notes.push_back(estimator_note(reg));
  if (reg.estimator != EstimatorKind::Mac) return;
  for (const auto& run : report.runs) {
    const int evaluated = static_cast<int>(
        std::count_if(run.pairs.begin(), run.pairs.end(), [](const PairMetrics& p) { return p.evaluated; }));
    report.notes.push_back(run.method + " " + run.benchmark + " kp=" + std::to_string(run.keypoints) + " " +
                           run.noise.label() + ": MAC hypothesis kept on " + std::to_string(run.mac_wins) + " of " +
                           std::to_string(evaluated) + " pairs" +
                           (run.fallbacks ? ", RANSAC fallback on " + std::to_string(run.fallbacks) : ""));
  }
}

// Every setting of the grid: one Registrar per method and keypoint count (an SCNN one loads its model), the
// noise loop innermost.
void run_grid(const BenchmarkConfig& cfg, const std::vector<Dataset>& datasets, BenchmarkReport& report) {
  const std::vector<NoiseConfig> noises = noise_settings(cfg);
  Progress progress(int(pairs_per_setting(datasets) * cfg.methods.size() * cfg.keypoints.size() * noises.size()),
                    cfg.progress);
  const Grid grid{cfg, datasets, scenes_in_order(datasets), progress};
  for (const auto& method : cfg.methods)
    for (int kp : cfg.keypoints) {
      const RegistrarConfig rc = registrar_config(cfg, method, kp);
      const Registrar registrar(rc);
      for (const auto& noise : noises)
        for (auto& run : run_setting(grid, Setting{method, kp, noise}, registrar, method_key(method, rc)))
          report.runs.push_back(std::move(run));
    }
}

}  // namespace

BenchmarkReport run_benchmark(const BenchmarkConfig& cfg) {
  check_config(cfg);
  Stopwatch total;
  BenchmarkReport report;
  std::vector<Dataset> datasets = load_datasets(cfg);
  report.dataset_name = to_string(cfg.dataset_type) + ":" + cfg.dataset_dir;
  for (const auto& d : datasets) note_dataset(cfg, d, report);
  if (cfg.max_pairs > 0)
    report.notes.push_back("--max-pairs " + std::to_string(cfg.max_pairs) +
                           ": only the first pairs of each benchmark were run");
  if (cfg.dataset_type == DatasetType::Kitti && cfg.kitti_refine_icp) refine_kitti_gt(datasets);
  run_grid(cfg, datasets, report);
  note_describe_settings(cfg, report);
  note_estimate_settings(cfg, report);
  report.seconds_total = total.seconds();
  return report;
}

}  // namespace spherenet::eval
