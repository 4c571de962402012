// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/multiway/edge_information.hpp>
#include <spherenet/multiway/edge_refinement.hpp>
#include <spherenet/multiway/scene_registrar.hpp>

#include <sstream>

namespace spherenet {
namespace {

// The target points (scan i's frame) of the correspondences within `distance` of the local estimate.
PointsD inlier_points(const RegistrationResult& r, const ScanFeatures& scan_i, const ScanFeatures& scan_j,
                      const Eigen::Matrix4d& T_local, double distance) {
  PointsD points;
  const Eigen::Matrix3d R = T_local.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T_local.topRightCorner<3, 1>();
  for (const Correspondence& c : r.correspondences) {
    const Eigen::Vector3d q = scan_i.features.keypoints[c.target].cast<double>();
    const Eigen::Vector3d p = scan_j.features.keypoints[c.source].cast<double>();
    if ((R * p + t - q).norm() <= distance) points.push_back(scan_i.offset + q);
  }
  return points;
}

}  // namespace

SceneRegistrar::SceneRegistrar(const RegistrationOptions& options, MultiwayConfig config, const PointsD& first,
                               const PointsD& second)
    : SceneRegistrar(prepare_run(options, first, second), std::move(config)) {}

SceneRegistrar::SceneRegistrar(RunSetup setup, MultiwayConfig config)
    : config_(std::move(config)), setup_(std::move(setup)) {
  registrar_ = std::make_unique<Registrar>(setup_.config, setup_.model);
  if (!config_.cache_dir.empty()) cache_ = std::make_unique<FeatureCache>(config_.cache_dir);
  if (cache_ && !config_.pair_settings.empty())
    pair_cache_ = std::make_unique<PairCache>(config_.cache_dir, config_.pair_settings);
}

SceneRegistrar::~SceneRegistrar() = default;

std::string SceneRegistrar::cache_key(const ScanInput& scan) const {
  RegistrarConfig c = setup_.config;
  if (registrar_->model()) c.model_path = registrar_->model()->path();  // the file actually loaded
  return FeatureCache::key(scan.content_hash
                               ? scan.content_hash
                               : fnv1a_64(scan.points.data(), scan.points.size() * sizeof(Eigen::Vector3d)),
                           c);
}

bool SceneRegistrar::cached(const ScanInput& scan) const { return cache_ && cache_->load(cache_key(scan)); }

ScanFeatures SceneRegistrar::describe(const ScanInput& scan) const {
  const std::string key = cache_ ? cache_key(scan) : std::string();
  if (cache_)
    if (auto hit = cache_->load(key)) return std::move(*hit);
  // Each scan in its own recentred frame, its sensor (the file's origin) at -offset, as Registrar::align
  // treats a pair.
  ScanFeatures s;
  s.offset = recentring_offset(scan.points);
  s.features = registrar_->describe(to_float(scan.points, s.offset), 0);
  s.features.viewpoint = (-s.offset).cast<float>();
  if (cache_) cache_->store(key, s);
  return s;
}

std::vector<std::pair<int, int>> SceneRegistrar::pairs(const std::vector<ScanFeatures>& scans) const {
  std::vector<Eigen::VectorXf> globals;
  globals.reserve(scans.size());
  for (const ScanFeatures& s : scans) globals.push_back(global_descriptor(s.features.descriptors));
  return candidate_pairs(globals, config_.pairing);
}

GraphEdge SceneRegistrar::align_pair(int i, int j, const ScanFeatures& scan_i, const ScanFeatures& scan_j,
                                     bool* cached) const {
  std::optional<GraphEdge> hit = pair_cache_ ? pair_cache_->load(i, j, scan_i, scan_j) : std::nullopt;
  if (cached) *cached = hit.has_value();
  if (hit) return *hit;
  GraphEdge e = register_pair(i, j, scan_i, scan_j);
  if (pair_cache_) pair_cache_->store(e, scan_i, scan_j);
  return e;
}

GraphEdge SceneRegistrar::register_pair(int i, int j, const ScanFeatures& scan_i, const ScanFeatures& scan_j) const {
  const RegistrationResult r = registrar_->align(scan_j.features, scan_i.features);  // j onto i
  GraphEdge e;
  e.i = i;
  e.j = j;
  e.converged = r.converged;
  e.trusted = r.trusted;
  e.confidence = r.confidence;
  if (!r.converged) return e;
  e.T_i_j = in_original_frames(r.T_target_source, scan_j.offset, scan_i.offset);
  const double distance = setup_.config.trust.inlier_distance;
  const PointsD points = inlier_points(r, scan_i, scan_j, r.T_target_source, distance);
  e.information = information_matrix(points, distance);
  e.num_inliers = static_cast<int>(points.size());
  e.inlier_ratio = r.num_correspondences ? static_cast<double>(points.size()) / r.num_correspondences : 0.0;
  const std::size_t keypoints = scan_j.features.keypoints.size();
  e.overlap = keypoints ? static_cast<double>(points.size()) / static_cast<double>(keypoints) : 0.0;
  for (const Eigen::Vector3d& q : points) e.inlier_centroid += q / static_cast<double>(points.size());
  return e;
}

GraphSolution SceneRegistrar::solve_graph(const std::vector<ScanInput>& scans, std::vector<GraphEdge> edges) const {
  const int n = static_cast<int>(scans.size());
  const double radius = setup_.scale.radius;
  PoseGraphConfig graph = config_.graph;
  if (graph.corroboration_confidence < 0.0) graph.corroboration_confidence = registrar_->corroboration_threshold();
  GraphSolution g = solve_pose_graph(n, std::move(edges), radius, graph);
  if (!config_.refine) return g;
  std::vector<RefinementScan> points;
  points.reserve(scans.size());
  for (const ScanInput& s : scans) points.push_back(refinement_scan(s.points, setup_.config.icp));
  if (refine_edges(points, g, g.edges, radius, setup_.config.trust.inlier_distance, setup_.config.icp, graph) == 0)
    return g;
  const int optimisations = g.optimisations;
  g = optimise_graph(n, std::move(g.edges), radius, graph);
  g.optimisations += optimisations;
  return g;
}

std::string SceneRegistrar::solve_step() const {
  return config_.refine ? "optimise the pose graph, refine its edges by ICP, optimise again"
                        : "optimise the pose graph";
}

SceneResult SceneRegistrar::solve(const std::vector<ScanInput>& scans, std::vector<GraphEdge> edges) const {
  GraphSolution g = solve_graph(scans, std::move(edges));
  SceneResult result;
  result.radius = setup_.scale.radius;
  result.optimisations = g.optimisations;
  result.edges = std::move(g.edges);
  result.scans.resize(scans.size());
  for (std::size_t s = 0; s < scans.size(); ++s) {
    ScanPose& p = result.scans[s];
    p.name = scans[s].name;
    p.component = g.component[s];
    p.registered = p.component >= 0;
    if (p.registered) p.T_map_scan = g.T_anchor_scan[s];
  }
  return result;
}

SceneResult SceneRegistrar::register_scans(const std::vector<ScanInput>& scans, const ProgressFn& progress) const {
  const auto say = [&](const std::string& line) {
    if (progress) progress(line);
  };
  std::vector<ScanFeatures> features;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    say("[" + std::to_string(k + 1) + "/" + std::to_string(scans.size()) + "] describe scan " + scans[k].name);
    features.push_back(describe(scans[k]));
  }
  const auto pair_list = pairs(features);
  std::vector<GraphEdge> edges;
  for (std::size_t k = 0; k < pair_list.size(); ++k) {
    const auto [i, j] = pair_list[k];
    bool cached = false;
    edges.push_back(align_pair(i, j, features[i], features[j], &cached));
    std::ostringstream line;
    line << "[" << k + 1 << "/" << pair_list.size() << "] pair " << i << "-" << j << ": "
         << (edges.back().trusted ? "trusted" : "not trusted") << ", confidence " << edges.back().confidence
         << (cached ? " (cached)" : "");
    say(line.str());
  }
  say(solve_step());
  return solve(scans, std::move(edges));
}

}  // namespace spherenet
