// End-to-end registration on real 3DMatch pairs (FPFH mode) and the SCNN runtime path (fixture model).
#include <spherenet/eval/datasets.hpp>
#include <spherenet/eval/metrics.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/registration/registrar.hpp>

#include <gtest/gtest.h>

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
  EXPECT_TRUE(r.trusted);
  EXPECT_GT(r.num_inliers, 30);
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

TEST(Registration, UnrelatedCloudsAreNotTrusted) {
  // Two random blobs share no geometry: whatever RANSAC returns must not pass the trust rule.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points a, b;
  for (int i = 0; i < 5000; ++i) a.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 5000; ++i) b.emplace_back(u(rng), u(rng), 0.1f * u(rng));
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
  EXPECT_EQ(r.num_source_keypoints, 300);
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
  RegistrarConfig ok;
  ok.descriptor = DescriptorKind::Fpfh;
  EXPECT_THROW(Registrar(ok).describe(Points(3, Point::Zero())), InputError);
}
