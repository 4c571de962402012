// SPDX-License-Identifier: BSD-3-Clause
// End-to-end registration on real 3DMatch pairs (FPFH mode) and the SCNN runtime path (fixture model).
#include <spherenet/eval/datasets.hpp>
#include <spherenet/eval/metrics.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/confidence.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/util/random.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <utility>

#include "test_helpers.hpp"

using namespace spherenet;

namespace {

// The official 3DMatch success test: xi^T Info xi / Info(0,0) <= 0.2^2.
bool official_success(const eval::GtPair& pair, const Eigen::Matrix4d& T_est) {
  return eval::official_rr_error(pair.T_gt, T_est, pair.info) <= 0.04;
}

const eval::GtPair* find_pair(const eval::Dataset& d, int target, int source) {
  for (const auto& p : d.pairs)
    if (p.target == target && p.source == source) return &p;
  return nullptr;
}

// Two random blobs that share no geometry.
std::pair<Points, Points> unrelated_blobs() {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points a, b;
  for (int i = 0; i < 5000; ++i) a.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 5000; ++i) b.emplace_back(u(rng), u(rng), 0.1f * u(rng));
  return {a, b};
}

}  // namespace

TEST(Registration, FpfhRegistersARealFullResolutionPairWithinTheOfficialThreshold) {
  if (!test::exists(test::mini_dir())) SPHERENET_MISSING_DATA("3dmatch-mini not found");
  const eval::Dataset d = eval::load_3dmatch(test::mini_dir(), "3DMatch");
  const eval::GtPair* pair = find_pair(d, 0, 4);  // non-consecutive: counted by the official RR
  ASSERT_NE(pair, nullptr);
  ASSERT_TRUE(pair->has_info);
  const Points target = load_cloud(test::mini_fragment(0)).points;
  const Points source = load_cloud(test::mini_fragment(4)).points;
  RegistrarConfig cfg;
  cfg.descriptor = DescriptorKind::Fpfh;
  const Registrar reg(cfg);
  const RegistrationResult r = reg.align(source, target);
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(official_success(*pair, r.T_target_source));
  // The verdict's evidence is there (the rounds may stop at 1000 keypoints, where fewer matches agree); a
  // trusted result met the model's minimum of 10 matches within the trust distance.
  EXPECT_GE(r.num_inliers, 10);
  EXPECT_GE(r.diagnostics.trust.inliers, 10);
  EXPECT_GT(r.diagnostics.trust.spread, 0.0);
  EXPECT_GE(r.diagnostics.trust.surface.on, 0.0);
}

TEST(Registration, BundledExamplePairAndDeterminism) {
  const std::string dir = test::source_dir() + "/examples/redkitchen";
  const Points target = load_cloud(dir + "/cloud_bin_5.ply").points;
  const Points source = load_cloud(dir + "/cloud_bin_6.ply").points;
  const Eigen::Matrix4d T_gt = load_matrix4(dir + "/T_5_6.txt");
  RegistrarConfig cfg;
  cfg.descriptor = DescriptorKind::Fpfh;
  const Registrar reg(cfg);
  const RegistrationResult a = reg.align(source, target);
  ASSERT_TRUE(a.converged);
  const double rre = eval::rotation_error_deg(T_gt.topLeftCorner<3, 3>(), a.T_target_source.topLeftCorner<3, 3>());
  const double rte = eval::translation_error(T_gt.topRightCorner<3, 1>(), a.T_target_source.topRightCorner<3, 1>());
  EXPECT_LT(rre, 5.0);
  EXPECT_LT(rte, 0.10);
  if (test::exists(test::mini_dir())) {
    const eval::Dataset d = eval::load_3dmatch(test::mini_dir(), "3DMatch");
    const eval::GtPair* pair = find_pair(d, 5, 6);
    ASSERT_NE(pair, nullptr);
    EXPECT_TRUE(official_success(*pair, a.T_target_source));
  }
  // Same seed -> the same result; another seed -> other keypoints.
  const RegistrationResult b = reg.align(source, target);
  EXPECT_EQ(a.T_target_source, b.T_target_source);
  EXPECT_EQ(a.num_inliers, b.num_inliers);
  // (the 5 cm surface has fewer than 5000 points, so use fewer keypoints to make the seed matter)
  RegistrarConfig few = cfg;
  few.num_keypoints = 1000;
  RegistrarConfig other = few;
  other.seed = 7;
  const Features f1 = Registrar(few).describe(source, 0);
  const Features f2 = Registrar(other).describe(source, 0);
  EXPECT_EQ(f1.keypoints.size(), 1000u);
  EXPECT_NE(f1.keypoints[0], f2.keypoints[0]);
  EXPECT_EQ(Registrar(few).describe(source, 0).keypoints[500], f1.keypoints[500]);
}

TEST(Registration, CyclesConfirmFromTheModelsLooserBarUnlessTheUserSetsOne) {
  // The bar for results that cycles must confirm (multiway) is the model's corroboration threshold, below its
  // trust threshold; a threshold the user sets is both.
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;
  const Registrar model_bars(rc);
  const ConfidenceModel& m = bundled_confidence_model("fpfh");
  EXPECT_EQ(model_bars.trust_threshold(), m.threshold);
  EXPECT_EQ(model_bars.corroboration_threshold(), m.corroboration_threshold);
  EXPECT_LT(model_bars.corroboration_threshold(), model_bars.trust_threshold());
  rc.trust.min_confidence = 0.7;
  const Registrar user_bar(rc);
  EXPECT_EQ(user_bar.trust_threshold(), 0.7);
  EXPECT_EQ(user_bar.corroboration_threshold(), 0.7);
}

TEST(Registration, UnrelatedCloudsAreNotTrusted) {
  // Two random blobs share no geometry: whatever RANSAC returns must not pass the trust rule.
  const auto [a, b] = unrelated_blobs();
  RegistrarConfig cfg;
  cfg.descriptor = DescriptorKind::Fpfh;
  cfg.num_keypoints = 1000;
  const RegistrationResult r = Registrar(cfg).align(a, b);
  EXPECT_FALSE(r.trusted);
}

TEST(Registration, ScnnPathRunsWithAFixtureModel) {
  const std::string model = test::fixture_dir() + "/tiny_scnn.pt";
  if (!test::exists(model)) SPHERENET_MISSING_DATA("fixture model missing: " << model);
  const std::string dir = test::source_dir() + "/examples/redkitchen";
  const Points target = load_cloud(dir + "/cloud_bin_5.ply").points;
  const Points source = load_cloud(dir + "/cloud_bin_6.ply").points;
  RegistrarConfig cfg;
  cfg.model_path = model;
  cfg.num_keypoints = 300;
  cfg.inference.bf16 = false;  // the thread-count check below is exact in fp32
  const Registrar reg(cfg);
  ASSERT_NE(reg.model(), nullptr);
  const Features f = reg.describe(source, 0);
  ASSERT_EQ(f.keypoints.size(), 300u);
  ASSERT_EQ(f.descriptors.rows(), 300);
  EXPECT_EQ(f.descriptors.cols(), reg.model()->info().descriptor_dim);
  for (int i = 0; i < f.descriptors.rows(); ++i) EXPECT_NEAR(f.descriptors.row(i).norm(), 1.f, 1e-4);
  // Thread count does not change the descriptors (patch seeds are per keypoint).
  RegistrarConfig one = cfg;
  one.num_threads = 1;
  const Features g = Registrar(one).describe(source, 0);
  EXPECT_LT((f.descriptors - g.descriptors).cwiseAbs().maxCoeff(), 1e-5);
  const RegistrationResult r = reg.align(f, reg.describe(target, 1));
  EXPECT_EQ(r.diagnostics.num_source_keypoints, 300);
}

TEST(Registration, ScnnKeypointsComeFromTheVoxelCopyWithoutStrayPoints) {
  const std::string model = test::fixture_dir() + "/tiny_scnn.pt";
  if (!test::exists(model)) SPHERENET_MISSING_DATA("fixture model missing: " << model);
  // A 1 m plane at 1 cm spacing (25 points per 5 cm voxel, 400 voxels) with 5% of its points thrown 0.5 m.
  const Points cloud = test::plane_with_strays(0.01f, 0.05, 0.5, 5);
  RegistrarConfig cfg;
  cfg.model_path = model;
  cfg.num_keypoints = 100000;                       // every point of the sampling cloud
  ASSERT_FLOAT_EQ(cfg.keypoint_voxel_size, 0.05f);  // the default: R / 6 at R = 0.30 m
  const Features f = Registrar(cfg).describe(cloud, 0);
  EXPECT_EQ(f.keypoints.size(), 400u);  // one per surface voxel, none for the stray points
  for (const auto& k : f.keypoints) ASSERT_LT(std::abs(k.z()), 0.01f);
  // The evidence surface comes from the same grid and keeps every voxel, the strays' too.
  const Points evidence = voxel_downsample(cloud, cfg.trust.inlier_distance);
  EXPECT_GT(evidence.size(), 800u);
  EXPECT_EQ(f.evidence_surface, evidence);
  cfg.keypoint_voxel_min_points = 1;  // every voxel: the strays are keypoints too
  EXPECT_GT(Registrar(cfg).describe(cloud, 0).keypoints.size(), 800u);
  cfg.keypoint_voxel_size = 0.f;  // the full cloud, and an evidence surface of its own
  const Features full = Registrar(cfg).describe(cloud, 0);
  EXPECT_EQ(full.keypoints.size(), cloud.size());
  EXPECT_EQ(full.evidence_surface, evidence);
}

// FPFH's surface (and so its keypoints) keeps every voxel by default, the classic baseline; with
// surface_min_points = 0 it leaves out the voxels of stray points as the SCNN copy does.
TEST(Registration, FpfhSurfaceLeavesOutStrayVoxelsOnlyWhenAsked) {
  const Points cloud = test::plane_with_strays(0.01f, 0.05, 0.5, 5);
  RegistrarConfig cfg;
  cfg.descriptor = DescriptorKind::Fpfh;
  cfg.num_keypoints = 100000;
  EXPECT_GT(Registrar(cfg).describe(cloud, 0).keypoints.size(), 800u);  // the strays' voxels too
  cfg.fpfh.surface_min_points = 0;
  const Features f = Registrar(cfg).describe(cloud, 0);
  EXPECT_EQ(f.keypoints.size(), 400u);
  for (const auto& k : f.keypoints) ASSERT_LT(std::abs(k.z()), 0.01f);
}

TEST(Registration, BadConfigurationIsAnInputError) {
  RegistrarConfig cfg;
  cfg.model_path = "/nonexistent/model.pt";
  EXPECT_THROW(Registrar{cfg}, InputError);
  RegistrarConfig fp;
  fp.descriptor = DescriptorKind::Fpfh;
  fp.ransac.inlier_threshold = 0.f;
  EXPECT_THROW(Registrar{fp}, InputError);
  EXPECT_THROW(parse_descriptor_kind("shot"), InputError);
  RegistrarConfig bad_voxel = fp;
  bad_voxel.ransac.inlier_threshold = 0.05f;
  bad_voxel.keypoint_voxel_size = std::nanf("");
  EXPECT_THROW(Registrar{bad_voxel}, InputError);
  bad_voxel.keypoint_voxel_size = -0.05f;
  EXPECT_THROW(Registrar{bad_voxel}, InputError);
  bad_voxel.keypoint_voxel_size = 0.05f;
  bad_voxel.keypoint_voxel_min_points = -1;
  EXPECT_THROW(Registrar{bad_voxel}, InputError);
  bad_voxel.keypoint_voxel_min_points = 0;
  bad_voxel.fpfh.surface_min_points = -1;
  EXPECT_THROW(Registrar{bad_voxel}, InputError);
  RegistrarConfig ok;
  ok.descriptor = DescriptorKind::Fpfh;
  EXPECT_THROW(Registrar(ok).describe(Points(3, Point::Zero())), InputError);
}

// ---------------------------------------------------------------- reliability regressions (issue 9)

namespace {

// Degenerate geometry, registered to itself: a correct identity exists but the data does not fix a rigid
// motion (slides along the line / in the plane), so the verdict must never be "trusted".
std::vector<std::pair<std::string, Points>> degenerate_clouds() {
  Points same(2000, Point(0.3f, -0.2f, 1.f)), line, plane;
  for (int i = 0; i < 4000; ++i) line.emplace_back(0.001f * i, 0.0005f * i, 0.f);
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 80; ++j) plane.emplace_back(0.02f * i, 0.02f * j, 0.f);
  return {{"identical points", same}, {"collinear", line}, {"coplanar", plane}};
}

}  // namespace

TEST(Registration, DegenerateCloudsAreNeverTrusted) {
  RegistrarConfig fpfh;
  fpfh.descriptor = DescriptorKind::Fpfh;
  fpfh.num_keypoints = 1000;
  std::vector<RegistrarConfig> configs = {fpfh};
  const std::string model = test::fixture_dir() + "/tiny_scnn.pt";
  if (test::exists(model)) {
    RegistrarConfig scnn;
    scnn.model_path = model;
    scnn.num_keypoints = 300;
    configs.push_back(scnn);
  }
  for (const RegistrarConfig& cfg : configs)
    for (const auto& [name, cloud] : degenerate_clouds()) {
      const Registrar reg(cfg);
      RegistrationResult r;
      try {
        r = reg.align(cloud, cloud);
      } catch (const InputError&) {
        continue;  // refusing the input is fine too
      }
      EXPECT_FALSE(r.trusted) << name << " (" << to_string(cfg.descriptor) << "): " << r.diagnostics.trust.inliers
                              << " inliers, spread " << r.diagnostics.trust.spread;
    }
}

// A loose RANSAC threshold makes RANSAC accept a wrong model with many "inliers"; the verdict counts at
// its own distance, so unrelated clouds stay untrusted whatever --threshold says.
TEST(Registration, TrustIsIndependentOfTheRansacThreshold) {
  const std::string dir = test::source_dir() + "/examples/redkitchen";
  Points room = load_cloud(dir + "/cloud_bin_5.ply").points;
  Rng rng(5);
  Points blob;
  for (int i = 0; i < 20000; ++i)
    blob.emplace_back(float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-1.5, 1.5)), float(rng.uniform(0, 0.3)));
  for (float threshold : {0.05f, 0.1f, 0.3f, 1.0f}) {
    RegistrarConfig cfg;
    cfg.descriptor = DescriptorKind::Fpfh;
    cfg.ransac.inlier_threshold = threshold;
    const RegistrationResult r = Registrar(cfg).align(blob, room);
    EXPECT_FALSE(r.trusted) << "threshold " << threshold << ": " << r.diagnostics.trust.inliers << " inliers ("
                            << r.diagnostics.trust.inlier_ratio << "), spread " << r.diagnostics.trust.spread;
  }
}

// A loose threshold's least-squares fit averages in every match within it: here 140 exact matches and 60
// off by 15-25 cm, all towards +x, so the fit over the 0.3 m inliers is ~4 cm off and the trust rule would
// judge a pose the exact matches do not support. The polish refits on the matches within the trust distance.
TEST(Registration, ALooseThresholdsPoseIsRefitOnTheMatchesWithinTheTrustDistance) {
  Rng rng(11);
  std::mt19937_64 engine(11);
  const Eigen::Matrix4d T = test::random_rigid(engine, 1.0);
  Features source, target;
  const int exact = 140, loose = 60, n = exact + loose;
  for (int i = 0; i < n; ++i) {
    const Point s(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-0.5, 0.5)));
    Point t = (T.topLeftCorner<3, 3>() * s.cast<double>() + T.topRightCorner<3, 1>()).cast<float>();
    if (i >= exact) {  // a 15-25 cm offset in the +x half-space
      Point d(float(rng.uniform(0.3, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)));
      t += d.normalized() * float(rng.uniform(0.15, 0.25));
    }
    source.keypoints.push_back(s);
    target.keypoints.push_back(t);
  }
  source.descriptors.resize(n, 32);  // shared random unit rows: the mutual matches are exactly (i, i)
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 32; ++k) source.descriptors(i, k) = float(rng.normal());
    source.descriptors.row(i).normalize();
  }
  target.descriptors = source.descriptors;
  const auto translation_error = [&](const RegistrationResult& r) {
    return (r.T_target_source.topRightCorner<3, 1>() - T.topRightCorner<3, 1>()).norm();
  };
  for (EstimatorKind kind : {EstimatorKind::Mac, EstimatorKind::Ransac}) {
    RegistrarConfig cfg;
    cfg.descriptor = DescriptorKind::Fpfh;  // no model; align(Features) only matches and estimates
    cfg.estimator = kind;
    cfg.num_threads = 1;
    cfg.ransac.inlier_threshold = 0.3f;
    cfg.polish_at_trust_distance = false;
    const RegistrationResult plain = Registrar(cfg).align(source, target);
    ASSERT_TRUE(plain.converged) << to_string(kind);
    EXPECT_GT(translation_error(plain), 0.02) << to_string(kind) << ": the loose fit is biased";
    EXPECT_FALSE(plain.diagnostics.polished);
    cfg.polish_at_trust_distance = true;
    const RegistrationResult r = Registrar(cfg).align(source, target);
    ASSERT_TRUE(r.converged) << to_string(kind);
    EXPECT_TRUE(r.diagnostics.polished) << to_string(kind);
    EXPECT_LT(translation_error(r), 0.002) << to_string(kind);
    EXPECT_EQ(r.diagnostics.trust.inliers, exact) << to_string(kind);
    EXPECT_GT(r.diagnostics.trust.inliers, plain.diagnostics.trust.inliers) << to_string(kind);
    EXPECT_EQ(r.num_inliers, n) << to_string(kind) << ": the 0.3 m inliers of the refit pose";
    cfg.ransac.inlier_threshold = 0.05f;  // = the trust distance: nothing to polish
    EXPECT_FALSE(Registrar(cfg).align(source, target).diagnostics.polished) << to_string(kind);
  }
}

// A georeferenced copy of a real pair (UTM-like +500 km, +4000 km) gives the same estimate as the pair
// itself, through Registrar::align(PointsD, PointsD) (float storage alone quantised y to 0.25 m).
TEST(Registration, GeoreferencedPairGivesTheSameResult) {
  const std::string dir = test::source_dir() + "/examples/redkitchen";
  const PointsD target = read_cloud(dir + "/cloud_bin_5.ply").points;
  const PointsD source = read_cloud(dir + "/cloud_bin_6.ply").points;
  const Eigen::Vector3d shift(500000.0, 4000000.0, 0.0);
  PointsD far_target = target, far_source = source;
  for (auto& p : far_target) p += shift;
  for (auto& p : far_source) p += shift;
  RegistrarConfig cfg;
  cfg.descriptor = DescriptorKind::Fpfh;
  const Registrar reg(cfg);
  const RegistrationResult near = reg.align(source, target);
  const RegistrationResult far = reg.align(far_source, far_target);
  ASSERT_TRUE(near.converged && far.converged);
  EXPECT_EQ(far.target_offset, near.target_offset + shift);
  // Same rotation; the translation is the near one moved by the shift: t_far = t + s - R s.
  const Eigen::Matrix3d R = near.T_target_source.topLeftCorner<3, 3>();
  EXPECT_LT(eval::rotation_error_deg(R, far.T_target_source.topLeftCorner<3, 3>()), 0.1);
  const Eigen::Vector3d expected_t = near.T_target_source.topRightCorner<3, 1>() + shift - R * shift;
  EXPECT_LT((far.T_target_source.topRightCorner<3, 1>() - expected_t).norm(), 0.01);
  EXPECT_EQ(far.trusted, near.trusted);
}

// The registrar's rounds describe each cloud through one prepared state (the spheroid generator's index):
// rows in two calls through it equal one call without it, and another cloud's state is refused.
TEST(Registration, ScnnDescriberGivesTheSameRowsThroughItsPreparedCloud) {
  const std::string path = test::fixture_dir() + "/tiny_scnn.pt";
  if (!test::exists(path)) SPHERENET_MISSING_DATA("fixture model missing: " << path);
  const Points cloud = load_cloud(test::source_dir() + "/examples/redkitchen/cloud_bin_6.ply").points;
  InferenceConfig ic;
  ic.bf16 = false;
  const auto model = std::make_shared<const ScnnModel>(path, ic, 2);
  const ScnnDescriber describer(model, model->info().spheroid, KeypointSampling{}, 2);
  Features once, twice;
  for (std::size_t i = 0; i < cloud.size() && once.keypoints.size() < 200; i += 97) once.keypoints.push_back(cloud[i]);
  describer.compute(cloud, cloud, 7, once, 0, nullptr);
  const std::unique_ptr<PreparedCloud> prepared = describer.prepare(cloud);
  ASSERT_NE(prepared, nullptr);
  twice.keypoints.assign(once.keypoints.begin(), once.keypoints.begin() + 120);
  describer.compute(cloud, cloud, 7, twice, 0, prepared.get());
  twice.keypoints.insert(twice.keypoints.end(), once.keypoints.begin() + 120, once.keypoints.end());
  describer.compute(cloud, cloud, 7, twice, 120, prepared.get());
  ASSERT_EQ(twice.descriptors.rows(), once.descriptors.rows());
  EXPECT_EQ((twice.descriptors - once.descriptors).cwiseAbs().maxCoeff(), 0.f);

  const Points other(cloud.begin(), cloud.end());  // equal points, another cloud
  const std::unique_ptr<PreparedCloud> wrong = describer.prepare(other);
  Features f;
  f.keypoints = once.keypoints;
  EXPECT_THROW(describer.compute(cloud, cloud, 7, f, 0, wrong.get()), std::invalid_argument);
  EXPECT_EQ(FpfhDescriber(FpfhConfig{}, 2).prepare(cloud), nullptr);  // FPFH keeps nothing between rounds
}

// Effort that adapts: a round keeps the keypoints and descriptors of the round before (the draw and the patch
// seeds are prefix-stable), so the rounds on clouds equal the rounds on prefixes of one full describe.
TEST(Registration, KeypointRoundsAddToTheRoundBeforeAndEqualTheRoundsOnPrefixes) {
  const std::string dir = test::source_dir() + "/examples/redkitchen";
  const Points target = load_cloud(dir + "/cloud_bin_5.ply").points;
  const Points source = load_cloud(dir + "/cloud_bin_6.ply").points;
  const std::string model = test::fixture_dir() + "/tiny_scnn.pt";
  for (const DescriptorKind kind : {DescriptorKind::Fpfh, DescriptorKind::Scnn}) {
    if (kind == DescriptorKind::Scnn && !test::exists(model)) continue;
    RegistrarConfig cfg;
    cfg.descriptor = kind;
    cfg.model_path = kind == DescriptorKind::Scnn ? model : "";
    cfg.inference.bf16 = false;
    cfg.num_keypoints = 900;
    cfg.keypoint_rounds = {300, 600};
    const Registrar reg(cfg);
    EXPECT_EQ(reg.round_counts(), (std::vector<int>{300, 600, 900}));
    const Features full = reg.describe(source, 0);
    RegistrarConfig small = cfg;
    small.num_keypoints = 300;
    const Features first = Registrar(small).describe(source, 0);
    const Features lead = leading(full, 300);
    ASSERT_EQ(first.keypoints.size(), 300u);
    EXPECT_EQ(first.keypoints, lead.keypoints);
    EXPECT_EQ((first.descriptors - lead.descriptors).cwiseAbs().maxCoeff(), 0.f) << to_string(kind);

    const RegistrationResult on_clouds = reg.align(source, target);
    const RegistrationResult on_prefixes = reg.align_rounds(full, reg.describe(target, 1));
    EXPECT_EQ(on_clouds.T_target_source, on_prefixes.T_target_source) << to_string(kind);
    EXPECT_EQ(on_clouds.trusted, on_prefixes.trusted);
    EXPECT_EQ(on_clouds.diagnostics.keypoint_rounds, on_prefixes.diagnostics.keypoint_rounds);
    const int rounds = on_clouds.diagnostics.keypoint_rounds;
    ASSERT_GE(rounds, 1);
    ASSERT_LE(rounds, 3);
    // Only a trusted result stops the rounds early.
    if (rounds < 3) {
      EXPECT_TRUE(on_clouds.trusted);
    }
    EXPECT_EQ(on_clouds.diagnostics.num_source_keypoints, reg.round_counts()[static_cast<std::size_t>(rounds - 1)]);
  }
}

TEST(Registration, AnUntrustedPairRunsEveryKeypointRound) {
  const auto [a, b] = unrelated_blobs();
  RegistrarConfig cfg;
  cfg.descriptor = DescriptorKind::Fpfh;
  cfg.num_keypoints = 1200;
  cfg.keypoint_rounds = {400, 800};
  const RegistrationResult r = Registrar(cfg).align(a, b);
  EXPECT_FALSE(r.trusted);
  EXPECT_EQ(r.diagnostics.keypoint_rounds, 3);
  EXPECT_EQ(r.diagnostics.num_source_keypoints, 1200);
  cfg.keypoint_rounds = {800, 400};
  EXPECT_THROW(Registrar{cfg}, InputError);
  cfg.keypoint_rounds = {0};
  EXPECT_THROW(Registrar{cfg}, InputError);
}
