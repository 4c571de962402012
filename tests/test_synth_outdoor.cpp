// SPDX-License-Identifier: BSD-3-Clause
// Tests of the outdoor LiDAR generator: beams against analytic shapes (flat ground at known range, a wall),
// the range noise and dropout model, pose / calibration consistency through the benchmark's own KITTI reader,
// .bin files readable by load_cloud, determinism and parameter validation.
#include <spherenet/eval/datasets.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/synth/kitti_writer.hpp>
#include <spherenet/synth/lidar.hpp>
#include <spherenet/synth/outdoor_drive.hpp>
#include <spherenet/synth/outdoor_scene.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>
#ifdef _OPENMP
#include <omp.h>
#endif

using namespace spherenet;
using namespace spherenet::synth;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) { return test::temp_dir("outdoor", name); }

// Flat ground: top face of a large box at z = 0.
Geometry flat_ground(std::vector<float>& refl, float reflectance = 0.5f) {
  Geometry g;
  Placement p;
  p.t = Eigen::Vector3f(0, 0, -1);
  g.add_box(p, Eigen::Vector3f(500, 500, 1));
  g.build();
  refl.assign(1, reflectance);
  return g;
}

LidarConfig exact_lidar() {
  LidarConfig c;
  c.noise = false;
  c.random_dropout = 0;
  c.signal_min = 0;
  c.signal_full = 1e-9;
  c.max_incidence_deg = 90;
  return c;
}

OutdoorDatasetConfig small_dataset(const fs::path& out) {
  OutdoorDatasetConfig c;
  c.out_dir = out.string();
  c.scans = 24;
  c.lidar.azimuth_steps = 360;
  return c;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST(SynthLidar, BeamsHitFlatGroundAtAnalyticRange) {
  std::vector<float> refl;
  const Geometry g = flat_ground(refl);
  LidarConfig c = exact_lidar();
  c.azimuth_steps = 16;
  const double h = 1.73;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(3, -2, h);
  const LidarScan s = scan_lidar(g, refl, T, c, 1);
  int expected = 0;
  for (double e : c.elevations_deg)
    if (e < 0 && h / std::sin(-e * M_PI / 180) <= c.max_range && h / std::sin(-e * M_PI / 180) >= c.min_range)
      ++expected;
  ASSERT_EQ(static_cast<int>(s.points.size()), expected * c.azimuth_steps);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const Eigen::Vector3f& p = s.points[i];
    EXPECT_NEAR(p.z(), -h, 1e-4);  // on the plane, in the sensor frame
    const double elev = std::atan2(-p.z(), p.head<2>().norm());
    EXPECT_NEAR(p.norm(), h / std::sin(elev), 1e-3);
    // the elevation is one of the configured beams
    double best = 1e9;
    for (double e : c.elevations_deg) best = std::min(best, std::fabs(-elev * 180 / M_PI - e));
    EXPECT_LT(best, 1e-3);
    // exact intensity = reflectance * cos(incidence) = 0.5 * h / r
    EXPECT_NEAR(s.intensity[i], 0.5 * h / p.norm(), 1e-4);
  }
  // the steepest beam (-24.8 deg) is at 1.73 / sin(24.8 deg) = 4.124 m
  float closest = 1e9f;
  for (const auto& p : s.points) closest = std::min(closest, p.norm());
  EXPECT_NEAR(closest, h / std::sin(24.8 * M_PI / 180), 1e-3);
}

TEST(SynthLidar, WallAtKnownDistanceAndSensorRotation) {
  Geometry g;
  Placement wall;
  wall.t = Eigen::Vector3f(0, 20.5f, 0);  // wall face at world y = 20
  g.add_box(wall, Eigen::Vector3f(100, 0.5f, 50));
  g.build();
  std::vector<float> refl(1, 0.6f);
  LidarConfig c = exact_lidar();
  c.azimuth_steps = 8;  // every 45 deg: 0, 45 and 315 deg look at the wall
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();  // sensor x = world y
  const LidarScan s = scan_lidar(g, refl, T, c, 1);
  ASSERT_EQ(s.points.size(), 3 * c.elevations_deg.size());
  int straight = 0;
  for (const auto& p : s.points) {
    EXPECT_NEAR(p.x(), 20.0, 1e-3);
    const double elev = std::atan2(p.z(), p.head<2>().norm()), az = std::atan2(p.y(), p.x());
    EXPECT_NEAR(p.norm(), 20.0 / (std::cos(elev) * std::cos(az)), 2e-3);
    if (std::fabs(p.y()) < 1e-3) {
      ++straight;
      const double e = c.elevations_deg[straight - 1] * M_PI / 180;  // azimuth 0 comes first, beams in order
      EXPECT_NEAR(p.norm(), 20.0 / std::cos(e), 1e-3);
    }
  }
  EXPECT_EQ(straight, static_cast<int>(c.elevations_deg.size()));
}

TEST(SynthLidar, RangeNoiseMatchesConfiguredSigma) {
  std::vector<float> refl;
  const Geometry g = flat_ground(refl);
  for (double sigma : {0.02, 0.05}) {
    LidarConfig c = exact_lidar();
    c.noise = true;
    c.range_sigma = sigma;
    c.azimuth_steps = 2048;
    c.min_range = 0.5;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation().z() = 1.73;
    const LidarScan s = scan_lidar(g, refl, T, c, 7);
    ASSERT_GT(s.points.size(), 50000u);
    double sum = 0, sq = 0;
    for (std::size_t i = 0; i < s.points.size(); ++i) {
      const double e = s.points[i].norm() - s.true_range[i];
      sum += e;
      sq += e * e;
    }
    const double n = static_cast<double>(s.points.size()), mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 4 * sigma / std::sqrt(n)) << sigma;
    EXPECT_NEAR(sd, sigma, 0.02 * sigma) << sigma;
  }
}

TEST(SynthLidar, DropoutsForGrazingWeakAndRandom) {
  std::vector<float> refl;
  const Geometry g = flat_ground(refl, 0.5f);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation().z() = 1.73;
  LidarConfig c = exact_lidar();
  c.azimuth_steps = 512;
  c.max_incidence_deg = 85;
  LidarScan s = scan_lidar(g, refl, T, c, 3);
  ASSERT_FALSE(s.points.empty());
  for (const auto& p : s.points) EXPECT_GE(-p.z() / p.norm(), std::cos(85 * M_PI / 180) - 1e-5);  // grazing cut
  // weak signal: reflectance 0.01 far away never returns with the default thresholds
  std::vector<float> dark;
  const Geometry gd = flat_ground(dark, 0.01f);
  LidarConfig d;
  d.noise = false;
  d.azimuth_steps = 256;
  d.random_dropout = 0;
  s = scan_lidar(gd, dark, T, d, 3);
  for (const auto& p : s.points) {
    const double cos_inc = -p.z() / p.norm();
    const double signal = 0.01 * cos_inc * std::min(1.0, std::pow(d.reference_range / p.norm(), 2));
    EXPECT_GT(signal, d.signal_min);
  }
  // random dropout rate on a surface with full signal
  LidarConfig r = exact_lidar();
  r.azimuth_steps = 2048;
  r.random_dropout = 0.1;
  const std::size_t all = scan_lidar(g, refl, T, exact_lidar(), 5).points.size();
  LidarConfig full = exact_lidar();
  full.azimuth_steps = 2048;
  const double n_full = static_cast<double>(scan_lidar(g, refl, T, full, 5).points.size());
  const double n_drop = static_cast<double>(scan_lidar(g, refl, T, r, 5).points.size());
  EXPECT_GT(all, 0u);
  EXPECT_NEAR(n_drop / n_full, 0.9, 0.01);
}

TEST(SynthOutdoor, DriveStaysOnTheRoadAtSensorHeight) {
  OutdoorSceneConfig sc;
  OutdoorDriveConfig dc;
  const int scans = 120;
  const OutdoorScene scene = generate_outdoor_scene(sc, required_route_length(dc, scans), 11);
  const Poses poses = generate_drive(scene, dc, scans, 12);
  ASSERT_EQ(poses.size(), static_cast<std::size_t>(scans));
  EXPECT_GT(scene.geometry.size(), 200u);
  for (const auto& T : poses) {
    // looking straight down from the sensor we see the road (not a sidewalk, car or building) at sensor height
    Ray ray{T.translation().cast<float>(), Eigen::Vector3f(0, 0, -1), 1e-3f, 10.f};
    const Hit h = scene.geometry.intersect(ray);
    ASSERT_TRUE(h.valid());
    EXPECT_NEAR(h.t, dc.sensor_height * T.linear()(2, 2), 0.01);
    EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-9);
  }
  for (std::size_t k = 1; k < poses.size(); ++k) {
    const double step = (poses[k].translation() - poses[k - 1].translation()).norm();
    EXPECT_GT(step, dc.speed * (1 - dc.speed_variation) / dc.scan_rate - 0.01);
    EXPECT_LT(step, dc.speed * (1 + dc.speed_variation) / dc.scan_rate + 0.01);
  }
}

TEST(SynthOutdoor, KittiFilesReadBackAndLandmarksAgreeAcrossPoses) {
  const fs::path out = temp_dir("layout");
  OutdoorDatasetConfig c = small_dataset(out);
  c.lidar.azimuth_steps = 1024;
  c.preview_png = (out / "preview.png").string();
  const auto stats = generate_outdoor_dataset(c);
  ASSERT_EQ(stats.size(), 1u);
  EXPECT_TRUE(fs::exists(out / "preview.png"));
  EXPECT_TRUE(fs::exists(out / "manifest.json"));
  // calib: P0..P3 and Tr with 12 numbers each; Tr maps velodyne forward to camera forward (z)
  std::ifstream calib(out / "sequences/00/calib.txt");
  std::string line;
  int lines = 0;
  while (std::getline(calib, line)) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    std::vector<double> v;
    double x;
    while (ss >> x) v.push_back(x);
    EXPECT_EQ(v.size(), 12u) << key;
    ++lines;
  }
  EXPECT_EQ(lines, 5);
  const Eigen::Isometry3d Tr = kitti_T_cam_velo();
  EXPECT_GT((Tr.linear() * Eigen::Vector3d::UnitX()).z(), 0.99);
  EXPECT_GT((Tr.linear() * Eigen::Vector3d::UnitZ()).y(), -1.01);
  EXPECT_LT((Tr.linear() * Eigen::Vector3d::UnitZ()).y(), -0.99);  // up = -y (camera y down)

  // the benchmark's reader: poses, calibration and the same test pairs as pairs.txt
  const eval::Dataset ds = eval::load_kitti(out.string(), {0}, c.pair_distance);
  std::ifstream pf(out / "sequences/00/pairs.txt");
  std::vector<std::pair<int, int>> written;
  int a, b;
  double dist;
  while (pf >> a >> b >> dist) {
    written.emplace_back(a, b);
    EXPECT_LE(dist, c.pair_distance);
  }
  ASSERT_EQ(written.size(), ds.pairs.size());
  ASSERT_FALSE(written.empty());
  for (std::size_t i = 0; i < written.size(); ++i) {
    EXPECT_EQ(ds.pairs[i].target, written[i].first);
    EXPECT_EQ(ds.pairs[i].source, written[i].second);
  }
  // first camera pose is the world origin
  std::ifstream poses(out / "poses/00.txt");
  Eigen::Matrix<double, 3, 4> P0;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) poses >> P0(r, k);
  EXPECT_LT((P0 - Eigen::Matrix<double, 3, 4>::Identity()).norm(), 1e-8);

  // .bin readable by load_cloud, 16 bytes a point, reflectance in [0, 1]
  const fs::path bin = out / "sequences/00/velodyne/000000.bin";
  const LoadedCloud cloud = load_cloud(bin.string());
  EXPECT_EQ(cloud.points.size() * 16, fs::file_size(bin));
  EXPECT_GT(cloud.points.size(), 10000u);
  {
    std::ifstream in(bin, std::ios::binary);
    std::vector<float> raw(cloud.points.size() * 4);
    in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * 4));
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      ASSERT_GE(raw[4 * i + 3], 0.f);
      ASSERT_LE(raw[4 * i + 3], 1.f);
      ASSERT_EQ(raw[4 * i], cloud.points[i].x());
    }
  }

  // exact landmarks: noise-free hits seen from scan a's pose, expressed in scans a and b, must map to the same
  // world point through the written poses + calibration (as read by the benchmark) and through T_gt
  const OutdoorSequence seq = plan_outdoor_sequence(c, 0);
  const auto& pair = ds.pairs.front();
  const Eigen::Isometry3d Ta = seq.T_world_velo[pair.target], Tb = seq.T_world_velo[pair.source];
  Eigen::Matrix4d Pa = Eigen::Matrix4d::Identity(), Pb = Eigen::Matrix4d::Identity();
  {
    std::ifstream pin(out / "poses/00.txt");
    for (int k = 0; k <= std::max(pair.target, pair.source); ++k) {
      Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 4; ++q) pin >> P(r, q);
      if (k == pair.target) Pa = P * Tr.matrix();
      if (k == pair.source) Pb = P * Tr.matrix();
    }
  }
  int landmarks = 0;
  for (int k = 0; k < 72; ++k) {
    const double az = k * 5 * M_PI / 180;
    const Eigen::Vector3d dir_s(std::cos(az), std::sin(az), -0.05);
    Ray ray{Ta.translation().cast<float>(), (Ta.linear() * dir_s.normalized()).cast<float>(), 1e-3f, 60.f};
    const Hit h = seq.scene.geometry.intersect(ray);
    if (!h.valid()) continue;
    const Eigen::Vector3d X = (ray.origin + h.t * ray.direction).cast<double>();
    const Eigen::Vector3d xa = Ta.inverse() * X, xb = Tb.inverse() * X;
    EXPECT_LT((Pa.topLeftCorner<3, 3>() * xa + Pa.topRightCorner<3, 1>() - Pb.topLeftCorner<3, 3>() * xb -
               Pb.topRightCorner<3, 1>())
                  .norm(),
              1e-4);
    EXPECT_LT((pair.T_gt.topLeftCorner<3, 3>() * xb + pair.T_gt.topRightCorner<3, 1>() - xa).norm(), 1e-4);
    ++landmarks;
  }
  EXPECT_GT(landmarks, 40);
  // sensor-to-sensor distance of the pair: just under the 10 m protocol distance
  EXPECT_LE((Ta.translation() - Tb.translation()).norm(), c.pair_distance);
  EXPECT_GT((Ta.translation() - Tb.translation()).norm(), c.pair_distance - 1.5);

  // scans: static points of scan 0 mapped through T_gt = inv(P_a) P_b land on scan b's surfaces
  const auto scan = [&](int id) {
    char name[32];
    std::snprintf(name, sizeof name, "%06d.bin", id);
    return load_cloud((out / "sequences/00/velodyne" / name).string()).points;
  };
  const Points A = scan(pair.target), B = scan(pair.source);
  auto median_nn = [&](const Eigen::Matrix4d& T_a_b) {
    std::vector<double> d;
    const Eigen::Matrix4f Tf = T_a_b.cast<float>();
    for (std::size_t i = 0; i < B.size(); i += 97) {
      const Eigen::Vector3f q = Tf.topLeftCorner<3, 3>() * B[i] + Tf.topRightCorner<3, 1>();
      // structures above the ground (facades, cars, poles) near scan a's sensor: densely sampled by both scans
      if (q.norm() > 20.f || q.z() < -1.0f) continue;
      float best = 1e30f;
      for (const auto& p : A) best = std::min(best, (p - q).squaredNorm());
      d.push_back(std::sqrt(best));
    }
    return median(d);
  };
  const double good = median_nn(pair.T_gt);
  EXPECT_LT(good, 0.1);
  // the same with the calibration left out (camera poses used as velodyne poses) is clearly worse
  const Eigen::Matrix4d Trm = Tr.matrix();
  const Eigen::Matrix4d no_calib = Trm * pair.T_gt * Trm.inverse();
  EXPECT_GT(median_nn(no_calib), 2 * good + 0.05) << median_nn(no_calib);
  fs::remove_all(out);
}

TEST(SynthOutdoor, SameSeedGivesIdenticalFilesForAnyThreadCount) {
  const fs::path a = temp_dir("seed_a"), b = temp_dir("seed_b"), d = temp_dir("seed_d");
  OutdoorDatasetConfig c = small_dataset(a);
  c.scans = 6;
#ifdef _OPENMP
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
#endif
  generate_outdoor_dataset(c);
#ifdef _OPENMP
  omp_set_num_threads(2);
#endif
  c.out_dir = b.string();
  generate_outdoor_dataset(c);
#ifdef _OPENMP
  omp_set_num_threads(saved);
#endif
  const int files = test::expect_identical_trees(a, b);
  EXPECT_EQ(files, 6 + 5);  // bins, calib, times, pairs, poses, manifest
  c.out_dir = d.string();
  c.seed = 1;
  generate_outdoor_dataset(c);
  EXPECT_NE(test::slurp(a / "sequences/00/velodyne/000003.bin"), test::slurp(d / "sequences/00/velodyne/000003.bin"));
  for (const auto& p : {a, b, d}) fs::remove_all(p);
}

TEST(SynthOutdoor, BadParametersAreClearInputErrors) {
  OutdoorDatasetConfig c = small_dataset(temp_dir("bad"));
  auto bad = [&](auto mutate) {
    OutdoorDatasetConfig x = c;
    mutate(x);
    EXPECT_THROW(x.validate(), InputError);
  };
  EXPECT_NO_THROW(c.validate());
  bad([](OutdoorDatasetConfig& x) { x.out_dir.clear(); });
  bad([](OutdoorDatasetConfig& x) { x.scans = 1; });
  bad([](OutdoorDatasetConfig& x) {
    x.first_sequence = 99;
    x.sequences = 2;
  });
  bad([](OutdoorDatasetConfig& x) { x.lidar.max_range = 1; });
  bad([](OutdoorDatasetConfig& x) { x.lidar.azimuth_steps = 2; });
  bad([](OutdoorDatasetConfig& x) { x.lidar.elevations_deg.clear(); });
  bad([](OutdoorDatasetConfig& x) { x.lidar.range_sigma = -1; });
  bad([](OutdoorDatasetConfig& x) { x.lidar.signal_full = 0; });
  bad([](OutdoorDatasetConfig& x) { x.scene.min_block = 10; });
  bad([](OutdoorDatasetConfig& x) { x.scene.slope = 0.5; });
  bad([](OutdoorDatasetConfig& x) { x.scene.car_density = 2; });
  bad([](OutdoorDatasetConfig& x) { x.drive.speed = 0; });
  bad([](OutdoorDatasetConfig& x) { x.drive.turn_radius = 1; });
  bad([](OutdoorDatasetConfig& x) { x.pair_distance = 0; });
  EXPECT_THROW(generate_outdoor_dataset([&] {
                 auto x = c;
                 x.scans = 0;
                 return x;
               }()),
               InputError);
  fs::remove_all(c.out_dir);
}
