// SPDX-License-Identifier: BSD-3-Clause
// The multiway module: information matrices, candidate pairs, the feature cache, the pose graph (exact
// synthetic edges, a wrong edge, untrusted edges, components), corroboration by cycles, the dense refinement
// and a synthetic scene end to end.
#include "test_helpers.hpp"

#include <spherenet/eval/datasets.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/multiway/candidate_pairs.hpp>
#include <spherenet/multiway/edge_refinement.hpp>
#include <spherenet/multiway/edge_information.hpp>
#include <spherenet/multiway/feature_cache.hpp>
#include <spherenet/multiway/graph_components.hpp>
#include <spherenet/multiway/pair_cache.hpp>
#include <spherenet/multiway/pose_graph.hpp>
#include <spherenet/multiway/scene_io.hpp>
#include <spherenet/multiway/scene_registrar.hpp>

using namespace spherenet;
namespace fs = std::filesystem;

namespace {

double rotation_deg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d D = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return std::acos(std::clamp((D.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
}

Eigen::Matrix4d small_motion(std::mt19937_64& rng, double deg, double metres) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(deg * M_PI / 180.0, axis).toRotationMatrix();
  T.topRightCorner<3, 1>() = metres * Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  return T;
}

// A trusted edge from ground-truth poses, its information from 50 points around the overlap.
GraphEdge true_edge(int i, int j, const std::vector<Eigen::Matrix4d>& T_world, std::mt19937_64& rng) {
  GraphEdge e;
  e.i = i;
  e.j = j;
  e.T_i_j = T_world[i].inverse() * T_world[j];
  e.converged = e.trusted = true;
  e.confidence = 0.99;
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  PointsD points;
  for (int k = 0; k < 50; ++k) points.emplace_back(u(rng), u(rng), u(rng));
  e.information = information_matrix(points, 0.05);
  e.num_inliers = 50;
  return e;
}

std::vector<Eigen::Matrix4d> trajectory(int n, std::mt19937_64& rng) {
  std::vector<Eigen::Matrix4d> T{Eigen::Matrix4d::Identity()};
  for (int k = 1; k < n; ++k) T.push_back(T.back() * small_motion(rng, 8.0, 0.3));
  return T;
}

}  // namespace

TEST(EdgeInformation, IsTheQuadraticFormOfThePointDisplacements) {
  std::mt19937_64 rng(7001);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  PointsD points;
  for (int k = 0; k < 20; ++k) points.emplace_back(u(rng), u(rng), u(rng));
  const double d = 0.1;
  const Matrix6d info = information_matrix(points, d);
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::Matrix<double, 6, 1> x;
    for (int k = 0; k < 6; ++k) x[k] = u(rng);
    double sum = 0.0;
    for (const auto& q : points) sum += (x.head<3>().cross(q) + x.tail<3>()).squaredNorm() / (d * d);
    EXPECT_NEAR(x.dot(info * x), sum, 1e-9 * sum);
  }
}

TEST(EdgeInformation, PointsOnALineLeaveTheRotationAboutItFree) {
  PointsD line;
  for (int k = 0; k < 10; ++k) line.emplace_back(0.1 * k, 0.0, 0.0);
  const Eigen::SelfAdjointEigenSolver<Matrix6d> solver(information_matrix(line, 0.05));
  EXPECT_NEAR(solver.eigenvalues()[0], 0.0, 1e-9);
  EXPECT_GT(solver.eigenvalues()[1], 1.0);
}

TEST(CandidatePairs, AllPairsForASmallScene) {
  std::vector<Eigen::VectorXf> globals(6, Eigen::VectorXf::Ones(4));
  const auto pairs = candidate_pairs(globals, PairingConfig{});
  EXPECT_EQ(pairs.size(), 15u);
}

TEST(CandidatePairs, WindowAndLoopCandidatesBeyondTheLimit) {
  // 30 scans with random global descriptors, except scans 2 and 25, which look alike: a loop candidate.
  std::mt19937_64 rng(7002);
  std::normal_distribution<float> n(0.f, 1.f);
  std::vector<Eigen::VectorXf> globals;
  for (int k = 0; k < 30; ++k) {
    Eigen::VectorXf g(16);
    for (int d = 0; d < 16; ++d) g[d] = n(rng);
    globals.push_back(g.normalized());
  }
  globals[25] = globals[2];
  PairingConfig config;
  config.all_pairs_max_scans = 20;
  config.sequential_window = 2;
  config.loop_candidates = 1;
  const auto pairs = candidate_pairs(globals, config);
  const auto has = [&](int i, int j) {
    return std::find(pairs.begin(), pairs.end(), std::make_pair(i, j)) != pairs.end();
  };
  EXPECT_TRUE(has(0, 1) && has(0, 2) && has(27, 29));
  EXPECT_FALSE(has(0, 3));
  EXPECT_TRUE(has(2, 25));
  EXPECT_TRUE(std::is_sorted(pairs.begin(), pairs.end()));
  EXPECT_LE(pairs.size(), 29u + 28u + 30u);
}

TEST(GlobalDescriptor, IsUnitLengthMeanAndMax) {
  DescriptorMatrix d(3, 2);
  d << 1, 0, 0, 1, 1, 1;
  const Eigen::VectorXf g = global_descriptor(d);
  EXPECT_EQ(g.size(), 4);
  EXPECT_NEAR(g.norm(), 1.f, 1e-6f);
  EXPECT_NEAR(g[0], g[1], 1e-6f);  // symmetric input, symmetric halves
}

TEST(PoseGraph, ExactEdgesGiveTheTruePoses) {
  std::mt19937_64 rng(7003);
  const std::vector<Eigen::Matrix4d> T = trajectory(6, rng);
  std::vector<GraphEdge> edges;
  for (int i = 0; i < 6; ++i)
    for (int j = i + 1; j < 6; ++j) edges.push_back(true_edge(i, j, T, rng));
  const GraphSolution s = solve_pose_graph(6, edges, 0.3);
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(s.component[k], 0);
    const Eigen::Matrix4d expected = T[0].inverse() * T[k];
    EXPECT_LT(rotation_deg(s.T_anchor_scan[k], expected), 1e-6);
    EXPECT_LT((s.T_anchor_scan[k].topRightCorner<3, 1>() - expected.topRightCorner<3, 1>()).norm(), 1e-6);
  }
  for (const GraphEdge& e : s.edges) EXPECT_EQ(e.status, EdgeStatus::Kept);
  EXPECT_EQ(s.optimisations, 1);
}

TEST(PoseGraph, AWrongTrustedEdgeIsDroppedWithItsReason) {
  std::mt19937_64 rng(7004);
  const std::vector<Eigen::Matrix4d> T = trajectory(6, rng);
  std::vector<GraphEdge> edges;
  for (int i = 0; i < 6; ++i)
    for (int j = i + 1; j < 6; ++j) {
      GraphEdge e = true_edge(i, j, T, rng);
      e.T_i_j = e.T_i_j * small_motion(rng, 0.3, 0.005);  // pairwise noise
      edges.push_back(e);
    }
  edges[7].T_i_j = edges[7].T_i_j * small_motion(rng, 30.0, 0.5);  // a wrong pose the verdict trusted
  edges[7].confidence = 1.0;  // the most confident edge: the spanning tree starts from it
  const GraphSolution s = solve_pose_graph(6, edges, 0.3);
  for (std::size_t k = 0; k < s.edges.size(); ++k)
    EXPECT_EQ(s.edges[k].status, k == 7 ? EdgeStatus::Inconsistent : EdgeStatus::Kept) << k;
  EXPECT_NE(s.edges[7].reason.find("disagrees"), std::string::npos);
  EXPECT_GT(s.edges[7].residual_rotation_deg, 10.0);
  EXPECT_EQ(s.optimisations, 2);
  for (int k = 0; k < 6; ++k) EXPECT_LT(rotation_deg(s.T_anchor_scan[k], T[0].inverse() * T[k]), 1.0) << k;
}

TEST(PoseGraph, UntrustedEdgesNeverJoinAndComponentsGoBySize) {
  std::mt19937_64 rng(7005);
  const std::vector<Eigen::Matrix4d> T = trajectory(7, rng);
  std::vector<GraphEdge> edges = {true_edge(0, 1, T, rng), true_edge(2, 3, T, rng), true_edge(3, 4, T, rng),
                                  true_edge(4, 5, T, rng), true_edge(5, 6, T, rng)};
  edges[4].trusted = false;      // scan 6 is joined only by an untrusted edge
  edges.push_back(GraphEdge{});  // a pair without a transform
  edges.back().i = 1;
  edges.back().j = 2;
  const GraphSolution s = solve_pose_graph(7, edges, 0.3);
  EXPECT_EQ(s.component, (std::vector<int>{1, 1, 0, 0, 0, 0, -1}));
  EXPECT_EQ(s.anchor, (std::vector<int>{2, 0}));
  EXPECT_EQ(s.edges[4].status, EdgeStatus::Untrusted);
  EXPECT_EQ(s.edges[5].status, EdgeStatus::NotConverged);
  EXPECT_LT(rotation_deg(s.T_anchor_scan[5], T[2].inverse() * T[5]), 1e-6);
  EXPECT_TRUE(s.T_anchor_scan[6].isIdentity());
}

namespace {

// An edge the pairwise verdict held back though its confidence is high (e.g. by the spread minimum).
GraphEdge held_back(GraphEdge e, double confidence = 0.95) {
  e.trusted = false;
  e.confidence = confidence;
  return e;
}

// True edges for the pairs, in order; those from `held` on are held back.
std::vector<GraphEdge> true_edges(const std::vector<std::pair<int, int>>& pairs, std::size_t held,
                                  const std::vector<Eigen::Matrix4d>& T, std::mt19937_64& rng) {
  std::vector<GraphEdge> edges;
  for (const auto& [i, j] : pairs) {
    edges.push_back(true_edge(i, j, T, rng));
    if (edges.size() > held) edges.back() = held_back(edges.back());
  }
  return edges;
}

PoseGraphConfig corroborating(double from = 0.9) {
  PoseGraphConfig c;
  c.corroboration_confidence = from;
  return c;
}

}  // namespace

TEST(Corroboration, TwoAgreeingEdgesJoinTwoParts) {
  std::mt19937_64 rng(7011);
  const std::vector<Eigen::Matrix4d> T = trajectory(6, rng);
  // Parts {0, 1, 2} and {3, 4, 5}; 2-3 and 1-4 join them the same way, 0-5 is wrong.
  std::vector<GraphEdge> edges = true_edges({{0, 1}, {1, 2}, {3, 4}, {4, 5}, {2, 3}, {1, 4}, {0, 5}}, 4, T, rng);
  edges[6].confidence = 0.99;
  edges[6].T_i_j = edges[6].T_i_j * small_motion(rng, 40.0, 0.5);
  const GraphSolution s = solve_pose_graph(6, edges, 0.3, corroborating());
  EXPECT_EQ(s.component, (std::vector<int>(6, 0)));
  for (int k : {4, 5}) {
    EXPECT_EQ(s.edges[k].status, EdgeStatus::Kept) << k;
    EXPECT_TRUE(s.edges[k].corroborated) << k;
    EXPECT_FALSE(s.edges[k].trusted) << k;
  }
  EXPECT_EQ(s.edges[6].status, EdgeStatus::Untrusted);
  EXPECT_FALSE(s.edges[0].corroborated);
  for (int k = 0; k < 6; ++k) EXPECT_LT(rotation_deg(s.T_anchor_scan[k], T[0].inverse() * T[k]), 1e-6) << k;
}

TEST(Corroboration, OneEdgeAloneARivalPlacementOrFewInliersJoinNothing) {
  std::mt19937_64 rng(7012);
  const std::vector<Eigen::Matrix4d> T = trajectory(6, rng);
  const std::vector<GraphEdge> parts = true_edges({{0, 1}, {1, 2}, {3, 4}, {4, 5}}, 4, T, rng);
  std::vector<GraphEdge> one = parts;
  one.push_back(held_back(true_edge(2, 3, T, rng)));
  EXPECT_EQ(solve_pose_graph(6, one, 0.3, corroborating()).component, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  // Two edges place {3, 4, 5} one way and two others (a symmetric object's flip) another: no majority.
  std::vector<GraphEdge> rival = parts;
  rival.push_back(held_back(true_edge(2, 3, T, rng)));
  rival.push_back(held_back(true_edge(1, 4, T, rng)));
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (auto [i, j] : {std::pair{0, 5}, std::pair{2, 4}}) {
    GraphEdge e = held_back(true_edge(i, j, T, rng));
    e.T_i_j = T[i].inverse() * T[0] * flip * T[0].inverse() * T[j];  // part {3, 4, 5} turned about scan 0
    rival.push_back(e);
  }
  const GraphSolution s = solve_pose_graph(6, rival, 0.3, corroborating());
  EXPECT_EQ(s.component, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  for (std::size_t k = 4; k < s.edges.size(); ++k) EXPECT_EQ(s.edges[k].status, EdgeStatus::Untrusted) << k;
  // Two agreeing edges of fewer than 10 inliers each join nothing either: cycles stand in for the spread of
  // the inliers, not for their number.
  std::vector<GraphEdge> few = parts;
  for (auto [i, j] : {std::pair{2, 3}, std::pair{1, 4}}) {
    few.push_back(held_back(true_edge(i, j, T, rng)));
    few.back().num_inliers = 8;
  }
  EXPECT_EQ(solve_pose_graph(6, few, 0.3, corroborating()).component, (std::vector<int>{0, 0, 0, 1, 1, 1}));
  few[4].num_inliers = few[5].num_inliers = 10;
  EXPECT_EQ(solve_pose_graph(6, few, 0.3, corroborating()).component, (std::vector<int>(6, 0)));
}

TEST(Corroboration, ClosesCyclesInsideAPartFromItsConfidenceOn) {
  std::mt19937_64 rng(7013);
  const std::vector<Eigen::Matrix4d> T = trajectory(4, rng);
  std::vector<GraphEdge> edges = true_edges({{0, 1}, {1, 2}, {2, 3}, {0, 2}, {1, 3}, {0, 3}}, 3, T, rng);
  edges[4].confidence = 0.5;
  // 7 deg off the path 0-1-2-3: within the consistency bounds (10 deg) but not within half of them
  edges[5].T_i_j = edges[5].T_i_j * small_motion(rng, 7.0, 0.0);
  const GraphSolution s = solve_pose_graph(4, edges, 0.3, corroborating());
  EXPECT_EQ(s.edges[3].status, EdgeStatus::Kept);
  EXPECT_TRUE(s.edges[3].corroborated);
  EXPECT_EQ(s.edges[4].status, EdgeStatus::Untrusted);  // below the confidence asked for
  EXPECT_EQ(s.edges[5].status, EdgeStatus::Untrusted);
  // Without a corroboration confidence (the library's default) nothing is kept that the verdict did not trust.
  for (const GraphEdge& e : solve_pose_graph(4, edges, 0.3).edges) EXPECT_EQ(e.status == EdgeStatus::Kept, e.trusted);
}

TEST(EdgeRefinement, IcpFromTheGraphsPosesRecoversTheTrueTransform) {
  // Two views of a bumpy surface (1 cm grid, 2 m x 2 m), scan 1 moved by T_true; the graph is 1.5 deg and
  // 2 cm off.
  std::mt19937_64 rng(7014);
  PointsD surface;
  for (double x = -1.0; x <= 1.0; x += 0.01)
    for (double y = -1.0; y <= 1.0; y += 0.01) surface.emplace_back(x, y, 0.15 * std::sin(3 * x) * std::cos(2 * y));
  const Eigen::Matrix4d T_true = small_motion(rng, 10.0, 0.3);
  PointsD scan0, scan1;
  for (const Eigen::Vector3d& p : surface) {
    if (p.x() < 0.5) scan0.push_back(p);
    if (p.x() > -0.5) scan1.push_back((T_true.inverse() * p.homogeneous()).head<3>());  // in scan 1's frame
  }
  IcpConfig icp;  // the defaults at R = 0.3 m: voxel 2.5 cm, distance 5 cm
  const std::vector<RefinementScan> scans = {refinement_scan(scan0, icp), refinement_scan(scan1, icp)};
  GraphSolution solution;
  solution.component = {0, 0};
  solution.T_anchor_scan = {Eigen::Matrix4d::Identity(), T_true * small_motion(rng, 1.5, 0.02)};
  std::vector<GraphEdge> edges = {true_edge(0, 1, {Eigen::Matrix4d::Identity(), T_true}, rng)};
  edges[0].T_i_j = solution.T_anchor_scan[1];  // the pairwise result the graph took
  edges[0].status = EdgeStatus::Kept;
  ASSERT_EQ(refine_edges(scans, solution, edges, 0.3, 0.05, icp, PoseGraphConfig{}), 1);
  EXPECT_TRUE(edges[0].refined);
  EXPECT_GT(edges[0].refined_points, 1000);
  EXPECT_LT(rotation_deg(edges[0].T_i_j, T_true), 0.1);
  EXPECT_LT((edges[0].T_i_j.topRightCorner<3, 1>() - T_true.topRightCorner<3, 1>()).norm(), 0.003);
  // Its information is the overlap's: every direction held (a bumpy surface), far more than 50 points give.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(edges[0].information);
  EXPECT_GT(eig.eigenvalues()(0), 0.0);
  // An untrusted edge is left alone, and a pose beyond the consistency bounds keeps its pairwise transform.
  std::vector<GraphEdge> others = edges;
  others[0].refined = false;
  others[0].status = EdgeStatus::Untrusted;
  EXPECT_EQ(refine_edges(scans, solution, others, 0.3, 0.05, icp, PoseGraphConfig{}), 0);
  PoseGraphConfig tight;
  tight.max_rotation_deg = 0.1;
  others[0].status = EdgeStatus::Kept;
  EXPECT_EQ(refine_edges(scans, solution, others, 0.3, 0.05, icp, tight), 0);
  EXPECT_FALSE(others[0].refined);
}

TEST(FeatureCache, RoundTripsExactlyAndIgnoresDamagedFiles) {
  const fs::path dir = test::temp_dir("multiway", "cache");
  const FeatureCache cache(dir.string());
  ScanFeatures s;
  s.offset = {1.0, -2.0, 3.0};
  s.features.viewpoint = {-1.f, 2.f, -3.f};
  s.features.keypoints = {Point(0.1f, 0.2f, 0.3f), Point(1.f, 2.f, 3.f)};
  s.features.descriptors = DescriptorMatrix::Random(2, 5);
  const std::string key = FeatureCache::key(42, RegistrarConfig{});
  EXPECT_NE(key, FeatureCache::key(43, RegistrarConfig{}));
  RegistrarConfig other;
  other.num_keypoints = 1234;
  EXPECT_NE(key, FeatureCache::key(42, other));
  EXPECT_FALSE(cache.load(key));
  cache.store(key, s);
  const auto back = cache.load(key);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->offset, s.offset);
  EXPECT_EQ(back->features.keypoints, s.features.keypoints);
  EXPECT_EQ(back->features.descriptors, s.features.descriptors);
  EXPECT_EQ(back->features.viewpoint, s.features.viewpoint);
  // Truncated, then one flipped byte: both read as absent.
  std::string bytes = test::slurp(cache.path_of(key));
  std::ofstream(cache.path_of(key), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_FALSE(cache.load(key));
  bytes[bytes.size() / 2] ^= 0x40;
  std::ofstream(cache.path_of(key), std::ios::binary) << bytes;
  EXPECT_FALSE(cache.load(key));
  fs::remove_all(dir);
}

TEST(PairCache, HitsOnlyForTheSameFeaturesAndSettings) {
  const fs::path dir = test::temp_dir("multiway", "pairs");
  std::mt19937_64 rng(7007);
  const std::vector<Eigen::Matrix4d> T = trajectory(2, rng);
  ScanFeatures a, b;
  a.features.descriptors = DescriptorMatrix::Random(3, 4);
  b.features.descriptors = DescriptorMatrix::Random(3, 4);
  const PairCache cache(dir.string(), "settings A");
  EXPECT_FALSE(cache.load(0, 1, a, b));
  cache.store(true_edge(0, 1, T, rng), a, b);
  const auto hit = cache.load(4, 7, a, b);  // the same scans, elsewhere in another scene's order
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->i, 4);
  EXPECT_EQ(hit->j, 7);
  EXPECT_FALSE(cache.load(0, 1, b, a));
  EXPECT_FALSE(PairCache(dir.string(), "settings B").load(0, 1, a, b));
  b.features.descriptors(0, 0) += 1.f;
  EXPECT_FALSE(cache.load(0, 1, a, b));
  fs::remove_all(dir);
}

TEST(SceneIo, EdgeFilesRoundTripExactly) {
  std::mt19937_64 rng(7006);
  const std::vector<Eigen::Matrix4d> T = trajectory(2, rng);
  EdgeFile file;
  file.scans = {"a.ply", "b.ply"};
  file.settings = "x";
  file.pairs_total = 1;
  file.edges = {true_edge(0, 1, T, rng)};
  file.edges[0].inlier_centroid = {0.1, 1.0 / 3.0, 2e-17};
  const EdgeFile back = parse_edge_file(edge_file_json(file), "test");
  ASSERT_EQ(back.edges.size(), 1u);
  EXPECT_EQ(back.edges[0].T_i_j, file.edges[0].T_i_j);
  EXPECT_EQ(back.edges[0].information, file.edges[0].information);
  EXPECT_EQ(back.edges[0].inlier_centroid, file.edges[0].inlier_centroid);
  EXPECT_THROW(parse_edge_file("{\"scans\": 1}", "test"), InputError);
}

namespace {

// A synthetic indoor scene from spherenet_synth (small frames, exact poses in poses/<scene>.log).
fs::path synthetic_scene(const fs::path& dir, int seed, const std::string& prefix, int fragments) {
  const std::string command = std::string(SPHERENET_BINARY_DIR) + "/spherenet_synth --out " + dir.string() +
                              " --scenes 1 --fragments " + std::to_string(fragments) + " --seed " +
                              std::to_string(seed) +
                              " --width 160 --height 120 --fx 120 --fy 120 --cx 80 --cy 60 --frames 20 --no-meshes"
                              " --quiet --threads 2 --prefix " +
                              prefix;
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return dir / "fragments" / (prefix + "-000");
}

ScanInput scan_of(const fs::path& file) {
  return {file.string(), read_cloud(file.string(), 10).points, file_content_hash(file.string())};
}

}  // namespace

TEST(SceneRegistrar, SyntheticSceneWithAnIntruder) {
  const fs::path dir = test::temp_dir("multiway", "scene");
  const fs::path scene = synthetic_scene(dir / "a", 7101, "mwa", 5);
  const fs::path other = synthetic_scene(dir / "b", 7102, "mwb", 3);
  std::vector<ScanInput> scans;
  scans.reserve(6);
  for (int k = 0; k < 5; ++k) scans.push_back(scan_of(scene / ("cloud_bin_" + std::to_string(k) + ".ply")));
  scans.insert(scans.begin() + 2, scan_of(other / "cloud_bin_1.ply"));  // scan 2: another room
  RegistrationOptions options;
  options.num_keypoints = 1000;
  MultiwayConfig config;
  config.cache_dir = (dir / "cache").string();
  const SceneRegistrar registrar(options, config, scans[0].points, scans[1].points);
  const SceneResult result = registrar.register_scans(scans);
  ASSERT_EQ(result.scans.size(), 6u);
  EXPECT_EQ(result.edges.size(), 15u);
  EXPECT_FALSE(result.scans[2].registered);
  EXPECT_EQ(result.scans[2].component, -1);
  const std::vector<eval::LogEntry> gt = eval::read_log_file((dir / "a/poses/mwa-000.log").string(), 4);
  ASSERT_EQ(gt.size(), 5u);
  const int fragment_of[6] = {0, 1, -1, 2, 3, 4};
  for (int s = 0; s < 6; ++s) {
    if (s == 2) continue;
    ASSERT_TRUE(result.scans[s].registered) << s;
    EXPECT_EQ(result.scans[s].component, 0);
    const Eigen::Matrix4d expected =
        Eigen::Matrix4d(gt[0].matrix).inverse() * Eigen::Matrix4d(gt[fragment_of[s]].matrix);
    EXPECT_LT(rotation_deg(result.scans[s].T_map_scan, expected), 3.0) << s;
    EXPECT_LT((result.scans[s].T_map_scan.topRightCorner<3, 1>() - expected.topRightCorner<3, 1>()).norm(),
              result.radius / 5)
        << s;
  }
  // A second run reads every scan from the cache and gives the same poses.
  for (const auto& s : scans) EXPECT_TRUE(registrar.cached(s));
  EXPECT_EQ(poses_json(registrar.register_scans(scans)), poses_json(result));
  fs::remove_all(dir);
}
