// SPDX-License-Identifier: BSD-3-Clause
// Free-space re-ranking (pose_verifier.hpp FreeSpace / choose_by_free_space, RegistrarConfig::free_space): a
// rectangular room scanned from inside. Turned by 90 deg, its long walls land inside the other scan's room,
// in space that scan's sensor saw through; the Registrar keeps the true pose over a wrong one with more
// correspondences, and skips the test when a cloud's sensor cannot be at its frame origin.
#include <spherenet/registration/pose_verifier.hpp>
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/surface_evidence.hpp>

#include <gtest/gtest.h>

#include "test_helpers.hpp"

#include <Eigen/Geometry>
#include <random>

using namespace spherenet;
using spherenet::test::transform_point;
using spherenet::test::yaw_motion;

namespace {

constexpr float kThreshold = 0.05f;

// The inside of a 6 x 4 x 3 m room (x in [-3, 3], y in [-2, 2], z in [-1, 2]) on a `step` grid, shifted by
// `phase` x step so that two samplings do not share points.
Points room(float step, float phase = 0.f) {
  Points pts;
  const auto grid = [&](float a0, float a1, float b0, float b1, auto&& put) {
    for (float a = a0 + phase * step; a <= a1; a += step)
      for (float b = b0 + phase * step; b <= b1; b += step) put(a, b);
  };
  for (float x : {-3.f, 3.f}) grid(-2.f, 2.f, -1.f, 2.f, [&](float y, float z) { pts.emplace_back(x, y, z); });
  for (float y : {-2.f, 2.f}) grid(-3.f, 3.f, -1.f, 2.f, [&](float x, float z) { pts.emplace_back(x, y, z); });
  for (float z : {-1.f, 2.f}) grid(-3.f, 3.f, -2.f, 2.f, [&](float x, float y) { pts.emplace_back(x, y, z); });
  return pts;
}

bool close_to(const Eigen::Matrix4d& est, const Eigen::Matrix4d& T) {
  const Eigen::Matrix3d d = est.topLeftCorner<3, 3>().transpose() * T.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI < 1.0 &&
         (est.topRightCorner<3, 1>() - T.topRightCorner<3, 1>()).norm() < 0.02;
}

// Two scans of the room: the target from the room's centre, the source from a sensor T_true away (its points
// in its own frame). Correspondences (shared descriptors, the rest random): `n_true` agree with T_true,
// `n_wrong` with T_wrong = the room turned 90 deg about the target sensor (source points of the short walls,
// which that turn lays behind the target's long walls, so the target keypoints they add are out of sight).
struct RoomPair {
  Features source, target;
  Eigen::Matrix4d T_true, T_wrong;
};

RoomPair room_pair(int n_true, int n_wrong, std::uint64_t seed) {
  RoomPair s;
  s.T_true = yaw_motion(20.0, {0.3, -0.2, 0.05});
  s.T_wrong = yaw_motion(90.0, {0, 0, 0}) * s.T_true;
  const Eigen::Matrix4d T_source_target = s.T_true.inverse();
  s.target.keypoints = room(0.25f);
  for (const Point& p : room(0.25f, 0.5f)) s.source.keypoints.push_back(transform_point(T_source_target, p));
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0.f, 1.f);
  const auto random_rows = [&](DescriptorMatrix& d, std::size_t n) {
    d.resize(static_cast<Eigen::Index>(n), 32);
    for (Eigen::Index i = 0; i < d.rows(); ++i) {
      for (int k = 0; k < 32; ++k) d(i, k) = g(rng);
      d.row(i).normalize();
    }
  };
  // Matched pairs: source keypoint i and an appended target keypoint at its image, one shared row.
  std::vector<std::pair<int, Point>> pairs;
  std::uniform_int_distribution<std::size_t> pick(0, s.source.keypoints.size() - 1);
  while (static_cast<int>(pairs.size()) < n_true + n_wrong) {
    const int i = static_cast<int>(pick(rng));
    const bool wrong = static_cast<int>(pairs.size()) >= n_true;
    const Point in_room = transform_point(s.T_true, s.source.keypoints[static_cast<std::size_t>(i)]);
    if (wrong && std::abs(std::abs(in_room.x()) - 3.f) > 1e-3f) continue;  // short walls only
    pairs.emplace_back(i,
                       transform_point(wrong ? s.T_wrong : s.T_true, s.source.keypoints[static_cast<std::size_t>(i)]));
  }
  random_rows(s.source.descriptors, s.source.keypoints.size());
  random_rows(s.target.descriptors, s.target.keypoints.size() + pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    s.target.keypoints.push_back(pairs[k].second);
    s.target.descriptors.row(static_cast<Eigen::Index>(s.target.keypoints.size() - 1)) =
        s.source.descriptors.row(pairs[k].first);
  }
  // The source sensor sits at its frame origin, the target's at its own: Features::viewpoint's default.
  return s;
}

RegistrarConfig config(int free_space_top_k, int threads = 1) {
  RegistrarConfig rc;
  rc.descriptor = DescriptorKind::Fpfh;  // no model; align(Features) only matches and estimates
  rc.num_threads = threads;
  rc.free_space.top_k = free_space_top_k;
  rc.free_space.min_keypoints = 500;  // the rooms have ~1700 keypoints
  return rc;
}

}  // namespace

TEST(FreeSpace, CountsWhatTheSensorSawThrough) {
  const Points target = room(0.05f);
  const FreeSpace space(target, Eigen::Vector3f::Zero(), 1.0f, 3 * kThreshold);
  const Points same = room(0.05f, 0.5f);
  const FreeSpace::Count on = space.count(same, Eigen::Matrix4d::Identity());
  EXPECT_GT(on.known, static_cast<long>(same.size() * 3 / 4));  // the room is seen all round
  EXPECT_LT(on.violating, on.known / 100);  // grazing bins of the floor and ceiling: the nearest is a bin's edge
  // Turned 90 deg: the long walls (y = +-2, 6 x 3 m each) come to x = -+2, inside the room.
  const FreeSpace::Count turned = space.count(same, yaw_motion(90.0, {0, 0, 0}));
  EXPECT_GT(static_cast<double>(turned.violating) / static_cast<double>(turned.known), 0.25);
  // Behind a wall is out of sight, not free; a point nearer than the wall by less than the margin is on it.
  const Points behind = {Point(4.f, 0.f, 0.f), Point(0.f, 3.f, 0.5f)};
  EXPECT_EQ(space.count(behind, Eigen::Matrix4d::Identity()).violating, 0);
  EXPECT_EQ(space.count({Point(2.9f, 0.1f, 0.f)}, Eigen::Matrix4d::Identity()).violating, 0);
  EXPECT_EQ(space.count({Point(2.5f, 0.1f, 0.f)}, Eigen::Matrix4d::Identity()).violating, 1);
  // A direction without a surface point is unknown; so is the sensor's own position.
  const FreeSpace open(Points{Point(3.f, 0.f, 0.f)}, Eigen::Vector3f::Zero(), 1.0f, 3 * kThreshold);
  EXPECT_EQ(open.count({Point(-1.f, 0.f, 0.f), Point(0.f, 0.f, 0.f)}, Eigen::Matrix4d::Identity()).known, 0);
  // The viewpoint moves the sensor: from (2, 0, 0) both points lie in front of the walls it faces.
  const FreeSpace moved(target, Eigen::Vector3f(2.0f, 0.f, 0.f), 1.0f, 3 * kThreshold);
  EXPECT_EQ(moved.count({Point(2.5f, 0.1f, 0.f)}, Eigen::Matrix4d::Identity()).violating, 1);
  EXPECT_EQ(moved.count({Point(-2.5f, 0.1f, 0.05f)}, Eigen::Matrix4d::Identity()).violating, 1);
}

TEST(FreeSpace, ShareIsCountedBothWaysAndChoosesThePlausiblePose) {
  const Points a = room(0.1f), b = room(0.1f, 0.5f);
  const FreeSpace sa(a, Eigen::Vector3f::Zero(), 1.0f, 3 * kThreshold);
  const FreeSpace sb(b, Eigen::Vector3f::Zero(), 1.0f, 3 * kThreshold);
  EXPECT_LT(free_space_share(sa, sb, a, b, Eigen::Matrix4d::Identity()), 0.01);
  const double turned = free_space_share(sa, sb, a, b, yaw_motion(90.0, {0, 0, 0}));
  EXPECT_GT(turned, 0.25);
  EXPECT_LT(turned, 0.75);
  // 60 supporters with a 30%+ share lose to 40 with none at power 4 (60 x 0.7^4 = 14); at power 0 the count wins.
  std::vector<PoseCandidate> c = {{yaw_motion(90.0, {0, 0, 0}), 60, -1.0, turned},
                                  {Eigen::Matrix4d::Identity(), 40, -1.0, 0.0}};
  EXPECT_EQ(choose_by_free_space(c, {60, 40}, 0.25, 4.0), 1);
  EXPECT_EQ(choose_by_free_space(c, {60, 40}, 0.25, 0.0), 0);
  EXPECT_EQ(choose_by_free_space(c, {60, 40}, 0.9, 4.0), 0);  // 40 < 0.9 x 60: not a candidate
  EXPECT_THROW(choose_by_free_space(c, {60}, 0.25, 4.0), std::invalid_argument);
  EXPECT_EQ(choose_by_free_space({}, {}, 0.25, 4.0), -1);
}

TEST(FreeSpace, RegistrarKeepsThePlausiblePoseOverMoreInliers) {
  const RoomPair s = room_pair(40, 60, 7);
  const RegistrationResult off = Registrar(config(0)).align(s.source, s.target);
  ASSERT_TRUE(off.converged);
  EXPECT_TRUE(close_to(off.T_target_source, s.T_wrong));  // the count alone keeps the turned room
  EXPECT_EQ(off.diagnostics.verification.candidates, 0);
  // (RANSAC is not asked: 100 of ~1000 mutual matches, most of them random, are beyond its 50k draws.)
  for (EstimatorKind kind : {EstimatorKind::Mac}) {
    RegistrarConfig rc = config(10);
    rc.estimator = kind;
    const RegistrationResult r = Registrar(rc).align(s.source, s.target);
    ASSERT_TRUE(r.converged) << to_string(kind);
    EXPECT_TRUE(close_to(r.T_target_source, s.T_true)) << to_string(kind);
    EXPECT_TRUE(r.diagnostics.verification.changed) << to_string(kind);
    EXPECT_GE(r.diagnostics.verification.candidates, 2) << to_string(kind);
    EXPECT_LT(r.diagnostics.verification.free_space_share, 0.05) << to_string(kind);
    EXPECT_GE(r.num_inliers, 38) << to_string(kind);
  }
}

TEST(FreeSpace, APoseInTheOtherSensorsFreeSpaceIsLessConfident) {
  // The re-ranking at power 0 keeps the count's choice, the turned room (60 inliers spread over two walls 6 m
  // apart); its share in the other sensor's free space lowers the confidence the same evidence has without it.
  const RoomPair s = room_pair(40, 60, 7);
  RegistrarConfig rc = config(10);
  rc.free_space.power = 0.0;
  rc.free_space.bin_deg = 3.f;  // bins as filled by these 25 cm-spaced keypoints as 1 deg by 5000 of a fragment
  const RegistrationResult r = Registrar(rc).align(s.source, s.target);
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(close_to(r.T_target_source, s.T_wrong));
  EXPECT_GT(r.diagnostics.verification.free_space_share, 0.2);
  TrustEvidence unseen = r.diagnostics.trust;
  unseen.free_space_share = 0.0;
  const ConfidenceModel& model = bundled_confidence_model("fpfh");
  const float distance = rc.trust.inlier_distance;
  EXPECT_LT(r.confidence, model.probability(confidence_features(unseen, distance)));
  EXPECT_NEAR(r.confidence, model.probability(confidence_features(r.diagnostics.trust, distance)), 1e-12);
  rc.trust.min_confidence = 1.5;
  EXPECT_THROW(Registrar{rc}, InputError);
}

TEST(FreeSpace, SkippedWhenASensorCannotBeAtTheOrigin) {
  // A viewpoint 1 km away (a cloud in a world frame, recentred): no test, the count decides.
  RoomPair s = room_pair(40, 60, 7);
  s.target.viewpoint = Eigen::Vector3f(1000.f, 0.f, 0.f);
  const RegistrationResult r = Registrar(config(10)).align(s.source, s.target);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.diagnostics.verification.candidates, 0);
  EXPECT_EQ(r.diagnostics.verification.free_space_share, -1.0);
  EXPECT_TRUE(close_to(r.T_target_source, s.T_wrong));
}

TEST(FreeSpace, SkippedForFewKeypoints) {
  // Fewer keypoints in a cloud than min_keypoints: no test.
  const RoomPair s = room_pair(40, 60, 7);
  RegistrarConfig rc = config(10);
  rc.free_space.min_keypoints = static_cast<int>(s.source.keypoints.size()) + 1;
  const RegistrationResult r = Registrar(rc).align(s.source, s.target);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.diagnostics.verification.candidates, 0);
  EXPECT_TRUE(close_to(r.T_target_source, s.T_wrong));
}

TEST(FreeSpace, DeterministicForAnyThreadCount) {
  const RoomPair s = room_pair(40, 60, 9);
  const RegistrationResult a = Registrar(config(10, 1)).align(s.source, s.target);
  const RegistrationResult b = Registrar(config(10, 2)).align(s.source, s.target);
  const RegistrationResult c = Registrar(config(10, 1)).align(s.source, s.target);
  ASSERT_TRUE(a.converged);
  EXPECT_EQ(a.T_target_source, b.T_target_source);
  EXPECT_EQ(a.T_target_source, c.T_target_source);
  EXPECT_EQ(a.diagnostics.verification.free_space_share, b.diagnostics.verification.free_space_share);
}

TEST(FreeSpace, BadSettingsAreErrors) {
  EXPECT_NO_THROW(check_free_space_config(FreeSpaceConfig{}));
  for (auto bad : {+[](FreeSpaceConfig& c) { c.top_k = -1; }, +[](FreeSpaceConfig& c) { c.margin_ratio = 0.f; },
                   +[](FreeSpaceConfig& c) { c.bin_deg = 0.f; }, +[](FreeSpaceConfig& c) { c.bin_deg = 100.f; },
                   +[](FreeSpaceConfig& c) { c.power = -1.0; }, +[](FreeSpaceConfig& c) { c.min_inlier_share = 2.0; },
                   +[](FreeSpaceConfig& c) { c.min_keypoints = -1; }}) {
    FreeSpaceConfig c;
    bad(c);
    EXPECT_THROW(check_free_space_config(c), InputError);
    RegistrarConfig rc;
    rc.descriptor = DescriptorKind::Fpfh;
    rc.free_space = c;
    EXPECT_THROW(Registrar{rc}, InputError);
  }
}

TEST(SurfaceEvidence, ARightPoseIsOnTheSurfaceAndAWrongOneIsNot) {
  // Two samplings of the room, the source seen from a sensor T_true away, both voxelised at the trust distance.
  const Eigen::Matrix4d T_true = yaw_motion(20.0, {0.3, -0.2, 0.05});
  const Points target = evidence_surface(room(0.02f), kThreshold);
  Points source;
  for (const Point& p : room(0.02f, 0.5f)) source.push_back(transform_point(T_true.inverse(), p));
  source = evidence_surface(source, kThreshold);
  const Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  const SurfaceEvidence right = surface_evidence(source, origin, target, origin, T_true, kThreshold);
  EXPECT_GT(right.on, 0.95);
  EXPECT_GT(right.tight, 0.95);
  EXPECT_GT(right.constraint, 0.05);  // six walls hold every direction of motion
  EXPECT_GT(right.spread, 15.0);      // the agreement fills the room (its thinnest std is 1.15 m = 23 trust distances)
  EXPECT_GE(right.free_space, 0.0);
  EXPECT_LT(right.free_space, 0.02);
  // Off by 2.5 trust distances along x: the side walls stay on, the end walls are near but not on.
  const Eigen::Matrix4d shifted = yaw_motion(0.0, {2.5 * kThreshold, 0, 0}) * T_true;
  const SurfaceEvidence off = surface_evidence(source, origin, target, origin, shifted, kThreshold);
  EXPECT_LT(off.tight, right.tight - 0.05);
  // Turned 90 deg: the long walls cross the room, into space the target's sensor saw through.
  const SurfaceEvidence turned =
      surface_evidence(source, origin, target, origin, yaw_motion(90.0, {0, 0, 0}) * T_true, kThreshold);
  EXPECT_LT(turned.on, 0.6);
  EXPECT_GT(turned.free_space, 0.2);
  // No surfaces: nothing scored; a sensor that cannot be at its origin: no free space.
  const SurfaceEvidence none = surface_evidence({}, origin, target, origin, T_true, kThreshold);
  EXPECT_EQ(none.on, -1.0);
  EXPECT_EQ(none.tight, -1.0);
  EXPECT_EQ(none.free_space, -1.0);
  const SurfaceEvidence far =
      surface_evidence(source, origin, target, Eigen::Vector3f(1000.f, 0.f, 0.f), T_true, kThreshold);
  EXPECT_GT(far.on, 0.95);
  EXPECT_EQ(far.free_space, -1.0);
}

TEST(SurfaceEvidence, OnePlaneDoesNotHoldThePose) {
  // A floor laid on a floor is on the surface everywhere, but slides along it and turns about its normal.
  Points floor;
  for (float x = -2.f; x <= 2.f; x += 0.02f)
    for (float y = -2.f; y <= 2.f; y += 0.02f) floor.emplace_back(x, y, -1.f);
  const Points surface = evidence_surface(floor, kThreshold);
  const Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  const SurfaceEvidence e = surface_evidence(surface, origin, surface, origin, Eigen::Matrix4d::Identity(), kThreshold);
  EXPECT_GT(e.on, 0.95);
  EXPECT_GE(e.constraint, 0.0);
  EXPECT_LT(e.constraint, 1e-3);
  EXPECT_LT(e.spread, 0.1);  // one plane: no extent across it
}

TEST(SurfaceEvidence, TheRegistrarJudgesOnTheCloudsSurfaces) {
  // Features without evidence surfaces (as precomputed by hand) are judged without them; describe() adds them.
  const RoomPair s = room_pair(40, 60, 7);
  const RegistrationResult bare = Registrar(config(10)).align(s.source, s.target);
  ASSERT_TRUE(bare.converged);
  EXPECT_EQ(bare.diagnostics.trust.surface.on, -1.0);
  RoomPair with = s;
  const Registrar registrar(config(10));
  registrar.add_surfaces(room(0.05f, 0.5f), with.target);
  Points source_cloud;
  for (const Point& p : room(0.05f)) source_cloud.push_back(transform_point(s.T_true.inverse(), p));
  registrar.add_surfaces(source_cloud, with.source);
  EXPECT_FALSE(with.source.evidence_surface.empty());
  const RegistrationResult r = registrar.align(with.source, with.target);
  ASSERT_TRUE(r.converged);
  EXPECT_TRUE(close_to(r.T_target_source, s.T_true));
  EXPECT_GT(r.diagnostics.trust.surface.on, 0.9);
  EXPECT_GT(r.diagnostics.trust.surface.tight, 0.9);
  EXPECT_LT(r.diagnostics.trust.surface.free_space, 0.02);
}
