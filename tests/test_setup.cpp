// SPDX-License-Identifier: BSD-3-Clause
// The user tier (registration/setup.hpp): a few choices resolved against the data in one order
// (defaults, scale, explicit settings), and the one-call register_clouds.
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/registration/pose_error.hpp>
#include <spherenet/registration/setup.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>

using namespace spherenet;

namespace {

struct ExamplePair {
  PointsD source, target;
  Eigen::Matrix4d T_gt;
};

ExamplePair example_pair() {
  const std::string dir = test::source_dir() + "/examples/redkitchen/";
  return {read_cloud(dir + "cloud_bin_6.ply").points, read_cloud(dir + "cloud_bin_5.ply").points,
          load_matrix4(dir + "T_5_6.txt")};
}

RegistrationOptions fpfh_options() {
  RegistrationOptions o;
  o.descriptor = DescriptorKind::Fpfh;  // no model to load
  o.num_threads = 2;
  return o;
}

}  // namespace

TEST(Setup, ScaledConfigKeepsTheExplicitSettings) {
  RegistrarConfig user;
  user.ransac.inlier_threshold = 0.2f;
  user.fpfh.voxel_size = 0.3f;
  user.estimator = EstimatorKind::Mac;
  ExplicitSettings given;
  given.inlier_threshold = true;
  given.estimator = true;
  const RegistrarConfig c = scaled_config(user, 2.0f, given);
  EXPECT_EQ(c.ransac.inlier_threshold, 0.2f);                                             // given: kept
  EXPECT_EQ(c.estimator, EstimatorKind::Mac);                                             // given: kept at street scale
  EXPECT_FLOAT_EQ(c.fpfh.voxel_size, FpfhConfig{}.voxel_size * 2.0f / kReferenceRadius);  // not given: scaled
  EXPECT_EQ(c.verify.top_k, kStreetVerifyTopK);
  EXPECT_EQ(scaled_config(user, 2.0f, {}).estimator, EstimatorKind::Ransac);
}

TEST(Setup, TheScaleComesFromTheRadiusThePresetOrTheData) {
  const ExamplePair p = example_pair();
  EXPECT_EQ(resolve_scale({0.5f, ""}, p.source, p.target, 0.3f).radius, 0.5f);
  EXPECT_EQ(resolve_scale({0.f, "outdoor"}, p.source, p.target, 0.3f).radius, 2.0f);
  const ScaleChoice automatic = resolve_scale({}, p.source, p.target, 0.3f);
  EXPECT_EQ(automatic.radius, 0.3f);  // a room view snaps to the model's R
  EXPECT_NE(automatic.reason.find("auto"), std::string::npos);
  EXPECT_THROW(check_scale_request({0.5f, "indoor"}), InputError);
  EXPECT_THROW(check_scale_request({0.f, "street"}), InputError);
}

TEST(Setup, UserChoicesOverTheAdvancedSettings) {
  const ExamplePair p = example_pair();
  RegistrationOptions o = fpfh_options();
  o.preset = "outdoor";
  o.estimator = EstimatorKind::Mac;
  o.inlier_threshold = 0.4f;
  o.num_keypoints = 1234;
  o.advanced.num_keypoints = 99;  // the user tier wins over its advanced copy
  const RunSetup s = prepare_run(o, p.source, p.target);
  EXPECT_EQ(s.model, nullptr);
  EXPECT_EQ(s.scale.radius, 2.0f);
  EXPECT_EQ(s.config.estimator, EstimatorKind::Mac);
  EXPECT_EQ(s.config.ransac.inlier_threshold, 0.4f);
  EXPECT_EQ(s.config.num_keypoints, 1234);
  EXPECT_EQ(s.config.verify.top_k, kStreetVerifyTopK);  // the rest follows the street scale
  o.radius = 1.0f;
  EXPECT_THROW(prepare_run(o, p.source, p.target), InputError);
}

TEST(Setup, RegisterCloudsMatchesTheRegistrarAtTheResolvedScale) {
  const ExamplePair p = example_pair();
  const RegistrationOptions o = fpfh_options();
  const RegistrationResult one_call = register_clouds(p.source, p.target, o);
  const RunSetup s = prepare_run(o, p.source, p.target);
  const RegistrationResult staged = Registrar(s.config, s.model).align(p.source, p.target);
  ASSERT_TRUE(one_call.converged);
  EXPECT_EQ(one_call.T_target_source, staged.T_target_source);
  EXPECT_TRUE(one_call.trusted);
  EXPECT_LT(rotation_error_deg(p.T_gt.topLeftCorner<3, 3>(), one_call.T_target_source.topLeftCorner<3, 3>()), 5.0);
}

// A caller's loader (e.g. the Python module's model cache) is asked for the model prepare_run would load.
TEST(Setup, PrepareRunTakesTheModelFromTheLoader) {
  const ExamplePair p = example_pair();
  RegistrationOptions o = fpfh_options();
  int calls = 0;
  const ModelLoader counting = [&calls](const RegistrarConfig& c) {
    ++calls;
    return Registrar::load_model(c);
  };
  EXPECT_EQ(prepare_run(o, p.source, p.target, counting).model, nullptr);
  EXPECT_EQ(calls, 0);  // FPFH loads none
  o.descriptor = DescriptorKind::Scnn;
  const RunSetup given = prepare_run(o, p.source, p.target, counting), own = prepare_run(o, p.source, p.target);
  EXPECT_EQ(calls, 1);
  ASSERT_NE(given.model, nullptr);
  EXPECT_EQ(given.model->path(), own.model->path());
  EXPECT_EQ(given.scale.radius, own.scale.radius);
  EXPECT_EQ(given.config.ransac.inlier_threshold, own.config.ransac.inlier_threshold);
}
