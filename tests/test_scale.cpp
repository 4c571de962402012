// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/scale.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace spherenet;

namespace {

// A box-shaped cloud of `n` points spanning `side` metres per axis (uniform), plus `outliers` far points.
Points box_cloud(float side, int n, int outliers, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.f, side);
  Points p;
  for (int i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < outliers; ++i) p.emplace_back(1000.f + static_cast<float>(i), -500.f, 20.f);
  return p;
}

}  // namespace

TEST(Scale, ReferenceRadiusGivesExactlyTheDefaults) {
  RegistrarConfig c;
  const RegistrarConfig defaults;
  apply_radius(c, kReferenceRadius);
  EXPECT_EQ(c.ransac.inlier_threshold, defaults.ransac.inlier_threshold);
  EXPECT_EQ(c.fpfh.voxel_size, defaults.fpfh.voxel_size);
  EXPECT_EQ(c.keypoint_voxel_size, defaults.keypoint_voxel_size);
  EXPECT_EQ(c.icp.voxel_size, defaults.icp.voxel_size);
  EXPECT_EQ(c.icp.max_correspondence_distance, defaults.icp.max_correspondence_distance);
  EXPECT_EQ(c.trust.inlier_distance, defaults.trust.inlier_distance);
  EXPECT_EQ(c.verify.same_translation, defaults.verify.same_translation);
  EXPECT_EQ(c.radius, kReferenceRadius);
}

TEST(Scale, EveryDistanceFollowsTheRadius) {
  RegistrarConfig c;
  apply_radius(c, 2.4f);  // 8x the reference
  EXPECT_FLOAT_EQ(c.ransac.inlier_threshold, 0.4f);
  EXPECT_FLOAT_EQ(c.fpfh.voxel_size, 0.4f);
  EXPECT_FLOAT_EQ(c.keypoint_voxel_size, 0.4f);
  EXPECT_FLOAT_EQ(c.icp.voxel_size, 0.2f);
  EXPECT_FLOAT_EQ(c.icp.max_correspondence_distance, 0.4f);
  EXPECT_FLOAT_EQ(c.trust.inlier_distance, 0.4f);
  EXPECT_NEAR(c.verify.same_translation, 0.8, 1e-6);
  EXPECT_EQ(c.verify.same_rotation_deg, RegistrarConfig{}.verify.same_rotation_deg);  // angles do not scale
  EXPECT_EQ(c.num_keypoints, RegistrarConfig{}.num_keypoints);                        // counts do not scale
  EXPECT_EQ(c.keypoint_voxel_min_points, RegistrarConfig{}.keypoint_voxel_min_points);
  EXPECT_EQ(c.ransac.max_iterations, RegistrarConfig{}.ransac.max_iterations);
  EXPECT_THROW(apply_radius(c, 0.f), InputError);
  EXPECT_THROW(apply_radius(c, -1.f), InputError);
  EXPECT_THROW(apply_radius(c, std::numeric_limits<float>::quiet_NaN()), InputError);
}

TEST(Scale, StreetScaleTurnsOnVerificationWithRansac) {
  RegistrarConfig room, street, edge;
  apply_scale(room, 0.6f);
  EXPECT_EQ(room.verify.top_k, 0);
  EXPECT_EQ(room.estimator, EstimatorKind::Mac);  // the default below street scale
  apply_scale(street, 2.0f);
  EXPECT_EQ(street.verify.top_k, kStreetVerifyTopK);
  EXPECT_EQ(street.estimator, EstimatorKind::Ransac);
  EXPECT_FLOAT_EQ(street.ransac.inlier_threshold, 2.0f / 6.f);  // and every distance, as apply_radius
  apply_scale(edge, kStreetRadius);
  EXPECT_EQ(edge.verify.top_k, kStreetVerifyTopK);
  EXPECT_EQ(edge.estimator, EstimatorKind::Ransac);
  EXPECT_EQ(nearest_model_radius(kStreetRadius * 1.001f, {0.30f, 2.0f}), 1);  // the same border as the models'
  EXPECT_EQ(nearest_model_radius(kStreetRadius * 0.999f, {0.30f, 2.0f}), 0);
}

TEST(Scale, ObjectPresetFollowsTheObjectWithinItsRange) {
  auto cube = [](float side) {
    PointsD d;
    for (const auto& p : box_cloud(side, 5000, 0, 3)) d.push_back(p.cast<double>());
    return d;
  };
  const PointsD bunny_sized = cube(0.15f), scene = cube(3.f), crumb = cube(0.01f), hall = cube(30.f);
  const ScaleChoice object = preset_scale(ScalePreset::Object, bunny_sized, scene);  // the smaller cloud decides
  EXPECT_NEAR(object.radius, 0.104 * std::pow(0.9 * 0.15 * std::sqrt(3.0), 0.8), 1e-3);
  EXPECT_GT(object.radius, kObjectRadiusMin);
  EXPECT_LT(object.radius, kObjectRadiusMax);
  EXPECT_NE(object.reason.find("--preset object"), std::string::npos);
  EXPECT_EQ(preset_scale(ScalePreset::Object, crumb, crumb).radius, kObjectRadiusMin);
  EXPECT_EQ(preset_scale(ScalePreset::Object, scene, scene).radius, kObjectRadiusMax);
  EXPECT_EQ(preset_scale(ScalePreset::Object, PointsD{}, PointsD{}).radius, preset_radius(ScalePreset::Object));
  EXPECT_EQ(preset_scale(ScalePreset::Indoor, hall, hall).radius, kReferenceRadius);  // fixed presets stay fixed
  EXPECT_EQ(preset_scale(ScalePreset::Outdoor, crumb, crumb).radius, 2.0f);
}

TEST(Scale, PresetsByName) {
  EXPECT_FLOAT_EQ(preset_radius(parse_scale_preset("object")), 0.05f);
  EXPECT_FLOAT_EQ(preset_radius(parse_scale_preset("indoor")), kReferenceRadius);
  EXPECT_FLOAT_EQ(preset_radius(parse_scale_preset("outdoor")), 2.0f);
  EXPECT_EQ(to_string(ScalePreset::Outdoor), "outdoor");
  EXPECT_THROW(parse_scale_preset("street"), InputError);
}

TEST(Scale, RobustExtentIgnoresFarOutliers) {
  const Points clean = box_cloud(2.f, 20000, 0, 1);
  const Points dirty = box_cloud(2.f, 20000, 200, 1);  // 1% of points 1 km away
  const double expected = 0.9 * 2.0 * std::sqrt(3.0);  // 5th..95th percentile box of a uniform 2 m cube
  EXPECT_NEAR(robust_extent(clean), expected, 0.05);
  EXPECT_NEAR(robust_extent(dirty), expected, 0.1);
  EXPECT_EQ(robust_extent(Points{}), 0.0);
  PointsD d;
  for (const auto& p : clean) d.push_back(p.cast<double>() + Eigen::Vector3d(5e5, 4e6, 0.0));  // far from the origin
  EXPECT_NEAR(robust_extent(d), robust_extent(clean), 1e-3);
}

TEST(Scale, AutoSnapsToTheModelRadiusNearItsScaleAndFollowsTheSmallerCloud) {
  // A room-sized view: the estimate is near 0.30 m, so the model's own radius is used.
  const ScaleChoice room = choose_radius_from_extents(3.5, 4.0, 0.30f);
  EXPECT_TRUE(room.snapped);
  EXPECT_EQ(room.radius, 0.30f);
  EXPECT_NEAR(room.estimate, 0.30f, 0.02f);
  // A 20 cm object against a 4 m scene: the object sets the scale, far below the model's.
  const ScaleChoice object = choose_radius_from_extents(0.2, 4.0, 0.30f);
  EXPECT_FALSE(object.snapped);
  EXPECT_NEAR(object.radius, 0.029f, 0.003f);
  EXPECT_EQ(object.extent, 0.2);
  EXPECT_NE(object.reason.find("source"), std::string::npos);
  // A street LiDAR scan (the synthetic one spans 42 m): the paper's KITTI radius, 2 m.
  const ScaleChoice street = choose_radius_from_extents(42.0, 45.0, 0.30f);
  EXPECT_FALSE(street.snapped);
  EXPECT_NEAR(street.radius, 2.0f, 0.1f);
  // The estimate grows with size, monotonically.
  float previous = 0.f;
  for (double s : {0.05, 0.2, 1.0, 10.0, 100.0}) {
    const float r = choose_radius_from_extents(s, s, 1e3f).radius;
    EXPECT_GT(r, previous);
    previous = r;
  }
  // Degenerate clouds fall back to the model's radius.
  EXPECT_EQ(choose_radius_from_extents(0.0, 3.0, 0.30f).radius, 0.30f);
  EXPECT_THROW(choose_radius_from_extents(1.0, 1.0, 0.f), InputError);
}

TEST(Scale, NearestModelRadiusInLogScale) {
  const std::vector<float> bundled = {0.30f, 2.0f};
  EXPECT_EQ(nearest_model_radius(0.026f, bundled), 0);  // an object: the indoor model
  EXPECT_EQ(nearest_model_radius(0.30f, bundled), 0);
  EXPECT_EQ(nearest_model_radius(0.70f, bundled), 0);  // below the geometric mean 0.775 m
  EXPECT_EQ(nearest_model_radius(0.85f, bundled), 1);
  EXPECT_EQ(nearest_model_radius(6.0f, bundled), 1);
  EXPECT_EQ(nearest_model_radius(1.0f, {0.5f, 2.0f}), 0);  // a tie: the first
  EXPECT_EQ(nearest_model_radius(1.0f, {}), -1);
}

TEST(Scale, RegistrarDescribesAtTheConfiguredRadius) {
  RegistrarConfig c;
  c.descriptor = DescriptorKind::Fpfh;
  EXPECT_EQ(Registrar(c).spheroid_config().radius, SpheroidConfig{}.radius);
  c.radius = 0.08f;
  const Registrar r(c);
  EXPECT_EQ(r.spheroid_config().radius, 0.08f);
  EXPECT_EQ(r.spheroid_config().voxel.radius, 0.08f);
  c.radius = -1.f;
  EXPECT_THROW(Registrar{c}, InputError);
}
