// SPDX-License-Identifier: BSD-3-Clause
// Tests of the synthetic scan generator: ray casting against analytic shapes, mesh reading, the sensor noise
// model, ground-truth files (overlap as stated, info SPD), determinism, parameter validation and furniture that
// stands where it should.
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/synth/dataset.hpp>
#include <spherenet/synth/mesh.hpp>
#include <spherenet/synth/raycast.hpp>
#include <spherenet/synth/sensor.hpp>

#include "synth/indoor_furniture.hpp"  // the scene's private building kit (tests see src/)
#include "test_helpers.hpp"

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#ifdef _OPENMP
#include <omp.h>
#endif

using namespace spherenet;
using namespace spherenet::synth;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) { return test::temp_dir("synth", name); }

Ray ray(const Eigen::Vector3f& o, const Eigen::Vector3f& d) { return Ray{o, d, 1e-4f, 1e30f}; }

struct LogEntry {
  int i, j, n;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic> M;
};
std::vector<LogEntry> read_blocks(const fs::path& p, int size) {
  std::ifstream in(p);
  std::vector<LogEntry> out;
  LogEntry e;
  while (in >> e.i >> e.j >> e.n) {
    e.M.resize(size, size);
    for (int r = 0; r < size; ++r)
      for (int c = 0; c < size; ++c) in >> e.M(r, c);
    out.push_back(e);
  }
  return out;
}

// Small, fast dataset config used by several tests.
IndoorDatasetConfig small_config(const fs::path& out) {
  IndoorDatasetConfig c;
  c.out_dir = out.string();
  c.fragments_per_scene = 6;
  c.seed = 42;
  c.scene.max_rooms = 1;
  c.camera.width = 160;
  c.camera.height = 120;
  c.camera.fx = c.camera.fy = 585.0 / 4;
  c.camera.cx = 80;
  c.camera.cy = 60;
  c.fusion.frames_per_fragment = 20;
  c.fusion.frame_step = 5;
  c.fusion.voxel = 0.02;
  c.trajectory.speed = 0.6;
  return c;
}

}  // namespace

// ------------------------------------------------------------------ ray casting vs analytic shapes

TEST(SynthRaycast, SphereBoxCylinderConeMatchAnalyticDistances) {
  Geometry g;
  Placement p;
  p.t = Eigen::Vector3f(0, 0, 5);
  p.scale = Eigen::Vector3f::Constant(1.0f);
  const int sphere = g.add_ellipsoid(p);
  p.t = Eigen::Vector3f(5, 0, 0);
  const int box = g.add_box(p, Eigen::Vector3f(0.5f, 1.f, 1.f));
  p.t = Eigen::Vector3f(0, 5, 0);
  const int cyl = g.add_cylinder(p, 0.5f, 1.f);  // axis z
  p.t = Eigen::Vector3f(0, -5, 0);
  const int cone = g.add_frustum(p, 1.0f, 0.0f, 1.f);  // apex at z = +1
  g.build();

  Hit h = g.intersect(ray({0, 0, 0}, {0, 0, 1}));
  ASSERT_TRUE(h.valid());
  EXPECT_EQ(h.shape, sphere);
  EXPECT_NEAR(h.t, 4.0f, 1e-5);
  EXPECT_NEAR(h.normal.z(), -1.f, 1e-5);
  // oblique ray to the sphere: compare with the closed form
  const Eigen::Vector3f d = Eigen::Vector3f(0.1f, 0.05f, 1.f).normalized();
  h = g.intersect(ray({0, 0, 0}, d));
  const Eigen::Vector3f c(0, 0, 5);
  const float b = d.dot(c), t_exact = b - std::sqrt(b * b - (c.squaredNorm() - 1.f));
  ASSERT_TRUE(h.valid());
  EXPECT_NEAR(h.t, t_exact, 1e-4);
  // unnormalised direction: t is in units of |d|
  h = g.intersect(ray({0, 0, 0}, {0, 0, 2}));
  EXPECT_NEAR(h.t, 2.0f, 1e-5);

  h = g.intersect(ray({0, 0, 0}, {1, 0, 0}));
  EXPECT_EQ(h.shape, box);
  EXPECT_NEAR(h.t, 4.5f, 1e-5);
  EXPECT_NEAR(h.normal.x(), -1.f, 1e-5);

  h = g.intersect(ray({0, 0, 0}, {0, 1, 0}));
  EXPECT_EQ(h.shape, cyl);
  EXPECT_NEAR(h.t, 4.5f, 1e-5);
  h = g.intersect(ray({0, 5.2f, 3}, {0, 0, -1}));  // onto the top cap
  EXPECT_EQ(h.shape, cyl);
  EXPECT_NEAR(h.t, 2.0f, 1e-5);
  EXPECT_NEAR(h.normal.z(), 1.f, 1e-5);

  // cone at height z = 0 has radius 0.5: horizontal ray hits at 5 - 0.5
  h = g.intersect(ray({0, 0, 0}, {0, -1, 0}));
  EXPECT_EQ(h.shape, cone);
  EXPECT_NEAR(h.t, 4.5f, 1e-4);
  h = g.intersect(ray({10, 10, 10}, {1, 1, 1}));
  EXPECT_FALSE(h.valid());
}

TEST(SynthRaycast, BevelCutsEdgesAndRotatedBoxes) {
  Geometry g;
  Placement p;
  g.add_box(p, Eigen::Vector3f(1, 1, 1), 0.2f);
  g.build();
  // along the diagonal towards an edge (x = y, z = 0): a sharp box is hit at the edge (1, 1, 0); the bevel
  // removes 0.2 from both faces, so the ray meets the chamfer plane x + y = 1.8 later, at (0.9, 0.9, 0).
  const Eigen::Vector3f o(3, 3, 0), d = Eigen::Vector3f(-1, -1, 0).normalized();
  Hit h = g.intersect(ray(o, d));
  ASSERT_TRUE(h.valid());
  const float t_sharp = (o - Eigen::Vector3f(1, 1, 0)).norm();
  const float t_bevel = (o - Eigen::Vector3f(0.9f, 0.9f, 0)).norm();
  EXPECT_NEAR(h.t, t_bevel, 1e-4);
  EXPECT_GT(h.t, t_sharp + 0.1f);
  EXPECT_NEAR(h.normal.x(), std::sqrt(0.5f), 1e-4);
  // face centre is untouched by the bevel
  h = g.intersect(ray({0, 0, 5}, {0, 0, -1}));
  EXPECT_NEAR(h.t, 4.f, 1e-5);

  // rotated + translated box: hit distance is invariant
  Geometry g2;
  Placement q;
  q.R = Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
  q.t = Eigen::Vector3f(1, -2, 0.5f);
  g2.add_box(q, Eigen::Vector3f(0.3f, 0.4f, 0.5f));
  g2.build();
  const Eigen::Vector3f n = q.R.col(2);  // local +z face normal
  const Eigen::Vector3f start = q.t + 2.f * n;
  h = g2.intersect(ray(start, -n));
  ASSERT_TRUE(h.valid());
  EXPECT_NEAR(h.t, 1.5f, 1e-4);
  EXPECT_NEAR(h.normal.dot(n), 1.f, 1e-4);
}

TEST(SynthRaycast, MeshCubeAgreesWithBoxAndScales) {
  TriangleMesh cube;
  for (int k = 0; k < 8; ++k)
    cube.vertices.emplace_back((k & 1) ? 1.f : -1.f, (k & 2) ? 1.f : -1.f, (k & 4) ? 1.f : -1.f);
  const int quads[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& q : quads) {
    cube.faces.emplace_back(q[0], q[1], q[2]);
    cube.faces.emplace_back(q[0], q[2], q[3]);
  }
  auto shape = std::make_shared<const MeshShape>(cube);
  Geometry gm, gb;
  Placement p;
  p.R = Eigen::AngleAxisf(0.4f, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  p.t = Eigen::Vector3f(0.2f, 0.1f, 0);
  p.scale = Eigen::Vector3f::Constant(0.5f);
  gm.add_mesh(p, shape);
  Placement pb = p;
  pb.scale = Eigen::Vector3f::Ones();
  gb.add_box(pb, Eigen::Vector3f::Constant(0.5f));
  gm.build();
  gb.build();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-0.4f, 0.4f);
  int hits = 0;
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector3f o(u(rng), u(rng), 3.f);
    const Eigen::Vector3f d = Eigen::Vector3f(u(rng) * 0.2f, u(rng) * 0.2f, -1.f);
    const Hit a = gm.intersect(ray(o, d)), b = gb.intersect(ray(o, d));
    ASSERT_EQ(a.valid(), b.valid());
    if (!a.valid()) continue;
    ++hits;
    EXPECT_NEAR(a.t, b.t, 1e-4);
    EXPECT_NEAR(std::fabs(a.normal.dot(b.normal)), 1.f, 1e-4);
  }
  EXPECT_GT(hits, 300);
}

// ------------------------------------------------------------------ mesh reader

TEST(SynthMesh, ReadsOffAsciiAndBinaryPly) {
  const fs::path dir = temp_dir("mesh");
  {
    std::ofstream os(dir / "quad.off");
    os << "OFF\n# comment\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  }
  TriangleMesh m = load_mesh((dir / "quad.off").string());
  EXPECT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.faces.size(), 2u);  // fanned
  {
    std::ofstream os(dir / "tri.ply");
    os << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty "
          "float c\n"
          "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 1\n1 0 0 1\n0 1 0 1\n3 0 1 2\n";
  }
  m = load_mesh((dir / "tri.ply").string());
  EXPECT_EQ(m.faces.size(), 1u);
  {
    std::ofstream os(dir / "bin.ply", std::ios::binary);
    os << "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty "
          "double z\n"
          "element face 1\nproperty list uchar uint vertex_indices\nend_header\n";
    const double v[9] = {0, 0, 0, 2, 0, 0, 0, 2, 0};
    os.write(reinterpret_cast<const char*>(v), sizeof v);
    const unsigned char n = 3;
    const std::uint32_t idx[3] = {0, 1, 2};
    os.write(reinterpret_cast<const char*>(&n), 1);
    os.write(reinterpret_cast<const char*>(idx), sizeof idx);
  }
  m = load_mesh((dir / "bin.ply").string());
  ASSERT_EQ(m.vertices.size(), 3u);
  EXPECT_FLOAT_EQ(m.vertices[1].x(), 2.f);
  normalize_mesh(m);
  EXPECT_NEAR(m.vertices[1].x() - m.vertices[0].x(), 1.f, 1e-6);
  {
    std::ofstream os(dir / "bad.off");
    os << "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
  }
  EXPECT_THROW(load_mesh((dir / "bad.off").string()), InputError);
  EXPECT_THROW(load_mesh((dir / "missing.off").string()), InputError);
  EXPECT_THROW(load_mesh((dir / "quad.obj").string()), InputError);
  fs::remove_all(dir);

  const std::string bunny = test::shared_dir() + "/data/stanford_bunny/reconstruction/bun_zipper_res4.ply";
  if (test::exists(bunny)) {
    const TriangleMesh b = load_mesh(bunny);
    EXPECT_EQ(b.vertices.size(), 453u);
    EXPECT_GT(b.faces.size(), 800u);
  }
}

// ------------------------------------------------------------------ sensor model

namespace {
// Depth statistics of a fronto-parallel wall at distance z over the central image region.
void wall_stats(const DepthSensorConfig& s, double z, double& mean, double& sd, int& valid) {
  Geometry g;
  Placement p;
  p.t = Eigen::Vector3f(0, 0, static_cast<float>(z) + 0.05f);
  g.add_box(p, Eigen::Vector3f(20, 20, 0.05f));
  g.build();
  CameraIntrinsics K;
  const DepthImage img = render_depth(g, Eigen::Isometry3d::Identity(), K, s, 11);
  double sum = 0, sum2 = 0;
  valid = 0;
  for (float d : img.depth)
    if (d > 0) {
      sum += d;
      sum2 += static_cast<double>(d) * d;
      ++valid;
    }
  mean = valid ? sum / valid : 0;
  sd = valid ? std::sqrt(std::max(0.0, sum2 / valid - mean * mean)) : 0;
}
}  // namespace

TEST(SynthSensor, NoiseGrowsWithDepthSquaredAsConfigured) {
  DepthSensorConfig s;
  s.disparity_subpixel = 0;  // Gaussian part only
  s.random_dropout = 0;
  for (double z : {1.0, 2.0, 3.0}) {
    double mean, sd;
    int valid;
    wall_stats(s, z, mean, sd, valid);
    ASSERT_GT(valid, 250000);
    EXPECT_NEAR(sd, depth_sigma(s, z), 0.05 * depth_sigma(s, z)) << "z = " << z;
    EXPECT_NEAR(mean, z, 0.002 * z * z) << "z = " << z;
  }
  // With quantisation: depths sit on the disparity lattice f*b / (k / subpixel).
  DepthSensorConfig q;
  q.random_dropout = 0;
  Geometry g;
  Placement p;
  p.t = Eigen::Vector3f(0, 0, 2.05f);
  g.add_box(p, Eigen::Vector3f(20, 20, 0.05f));
  g.build();
  CameraIntrinsics K;
  const DepthImage img = render_depth(g, Eigen::Isometry3d::Identity(), K, q, 5);
  const double fb = K.fx * q.baseline;
  int checked = 0;
  for (std::size_t i = 0; i < img.depth.size(); i += 97) {
    if (img.depth[i] <= 0) continue;
    const double k = fb / img.depth[i] * q.disparity_subpixel;
    EXPECT_NEAR(k, std::round(k), 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST(SynthSensor, RangeGrazingAndRandomDropouts) {
  DepthSensorConfig s;
  double mean, sd;
  int valid;
  wall_stats(s, 5.0, mean, sd, valid);  // beyond max_depth
  EXPECT_EQ(valid, 0);
  wall_stats(s, 0.3, mean, sd, valid);  // nearer than min_depth
  EXPECT_EQ(valid, 0);
  s.random_dropout = 0.2;
  wall_stats(s, 1.5, mean, sd, valid);
  EXPECT_NEAR(valid / (640.0 * 480.0), 0.8, 0.01);
  // a floor seen at grazing angles: no pixel beyond max_incidence survives
  Geometry g;
  Placement p;
  p.t = Eigen::Vector3f(0, 1.0f, 0);  // plane y = 0.95 in camera frame (y down): a floor 0.95 m below
  g.add_box(p, Eigen::Vector3f(50, 0.05f, 50));
  g.build();
  DepthSensorConfig s2;
  CameraIntrinsics K;
  const DepthImage img = render_depth(g, Eigen::Isometry3d::Identity(), K, s2, 3);
  const double cos_max = std::cos(s2.max_incidence_deg * M_PI / 180);
  int n = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      if (img.at(u, v) <= 0) continue;
      ++n;
      const Eigen::Vector3d d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      EXPECT_GE(std::fabs(d.normalized().y()), cos_max - 1e-6);  // incidence against the normal (0, 1, 0)
    }
  EXPECT_GT(n, 1000);
}

// ------------------------------------------------------------------ dataset, GT files, determinism

TEST(SynthDataset, GtPairsOverlapAsStatedAndInfoIsSpd) {
  const fs::path out = temp_dir("gt");
  IndoorDatasetConfig c = small_config(out);
  const auto stats = generate_indoor_dataset(c);
  ASSERT_EQ(stats.size(), 1u);
  const std::string scene = stats[0].name;
  std::vector<Points> frags;
  for (int f = 0; f < c.fragments_per_scene; ++f) {
    const fs::path p = out / "fragments" / scene / ("cloud_bin_" + std::to_string(f) + ".ply");
    ASSERT_TRUE(fs::exists(p));
    frags.push_back(load_cloud(p.string(), 0).points);
  }
  int pairs = 0;
  for (const std::string bench : {"3DMatch", "3DLoMatch"}) {
    const fs::path dir = out / "gt_result" / bench / scene;
    const auto logs = read_blocks(dir / "gt.log", 4);
    const auto infos = read_blocks(dir / "gt.info", 6);
    ASSERT_EQ(logs.size(), infos.size());
    std::ifstream ov(dir / "gt_overlap.log");
    for (std::size_t k = 0; k < logs.size(); ++k) {
      const auto& e = logs[k];
      ++pairs;
      EXPECT_LT(e.i, e.j);
      EXPECT_EQ(e.n, c.fragments_per_scene);
      EXPECT_EQ(infos[k].i, e.i);
      EXPECT_EQ(infos[k].j, e.j);
      std::string line;
      std::getline(ov, line);
      double stated = 0;
      int oi, oj;
      ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%lf", &oi, &oj, &stated), 3);
      EXPECT_EQ(oi, e.i);
      if (bench == "3DMatch")
        EXPECT_GE(stated, c.overlap.match_overlap);
      else {
        EXPECT_GE(stated, c.overlap.min_overlap);
        EXPECT_LT(stated, c.overlap.match_overlap);
      }
      // Independent brute-force check: fraction of j points with a neighbour in i after T, and vice versa.
      const Eigen::Matrix4d T = e.M;
      const Points& pi = frags[e.i];
      const Points pj = test::transform_points(frags[e.j], T);
      const float r2 = static_cast<float>(c.overlap.radius * c.overlap.radius);
      auto fraction = [&](const Points& a, const Points& b) {
        int hit = 0, n = 0;
        for (std::size_t q = 0; q < a.size(); q += std::max<std::size_t>(1, a.size() / 400)) {
          ++n;
          for (const auto& p : b)
            if ((p - a[q]).squaredNorm() <= r2) {
              ++hit;
              break;
            }
        }
        return static_cast<double>(hit) / n;
      };
      const double brute = std::min(fraction(pi, pj), fraction(pj, pi));
      EXPECT_NEAR(brute, stated, 0.07) << bench << " pair " << e.i << "-" << e.j;
      // info: symmetric positive definite, N * I in the translation block
      const Eigen::Matrix<double, 6, 6> I = infos[k].M;
      EXPECT_LT((I - I.transpose()).cwiseAbs().maxCoeff(), 1e-6 * I.cwiseAbs().maxCoeff());
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(I);
      EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
      EXPECT_NEAR(I(0, 0), I(1, 1), 1e-9);
      EXPECT_LE(I(0, 0), c.overlap.info_max_correspondences);
    }
  }
  EXPECT_GT(pairs, 0);
  EXPECT_TRUE(fs::exists(out / "manifest.json"));
  EXPECT_TRUE(fs::exists(out / "poses" / (scene + ".log")));
  fs::remove_all(out);
}

TEST(SynthDataset, InformationMatrixMatchesJacobianFormula) {
  Points pts = {Point(1, 2, 3), Point(-1, 0.5f, 2), Point(0.3f, -0.7f, 1.5f)};
  const Matrix6d I = information_matrix(pts);
  Matrix6d ref = Matrix6d::Zero();
  for (const auto& pf : pts) {
    const Eigen::Vector3d p = pf.cast<double>();
    Eigen::Matrix3d px;
    px << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
    Eigen::Matrix<double, 3, 6> J;
    J << Eigen::Matrix3d::Identity(), -px;
    ref += J.transpose() * J;
  }
  EXPECT_LT((I - ref).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_DOUBLE_EQ(I(0, 0), 3.0);
}

TEST(SynthDataset, SameSeedGivesIdenticalFilesForAnyThreadCount) {
  const fs::path a = temp_dir("det_a"), b = temp_dir("det_b"), d = temp_dir("det_c");
  IndoorDatasetConfig c = small_config(a);
  c.fragments_per_scene = 3;
#ifdef _OPENMP
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
#endif
  generate_indoor_dataset(c);
#ifdef _OPENMP
  omp_set_num_threads(2);
#endif
  c.out_dir = b.string();
  generate_indoor_dataset(c);
#ifdef _OPENMP
  omp_set_num_threads(saved);
#endif
  const int files = test::expect_identical_trees(a, b);
  EXPECT_GE(files, 3 + 6 + 2);
  c.seed = 43;  // another seed gives other fragments
  c.out_dir = d.string();
  const auto s = generate_indoor_dataset(c);
  EXPECT_NE(test::slurp(a / "fragments" / s[0].name / "cloud_bin_0.ply"),
            test::slurp(d / "fragments" / s[0].name / "cloud_bin_0.ply"));
  fs::remove_all(a);
  fs::remove_all(b);
  fs::remove_all(d);
}

TEST(SynthDataset, BadParametersAreClearInputErrors) {
  auto expect_error = [](const std::function<void(IndoorDatasetConfig&)>& edit, const std::string& needle) {
    IndoorDatasetConfig c = small_config(fs::temp_directory_path() / "spherenet_never_written");
    edit(c);
    try {
      generate_indoor_dataset(c);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error([](auto& c) { c.out_dir.clear(); }, "output directory");
  expect_error([](auto& c) { c.fusion.voxel = -1; }, "voxel");
  expect_error([](auto& c) { c.sensor.min_depth = 5; }, "min_depth");
  expect_error([](auto& c) { c.camera.fx = 0; }, "focal");
  expect_error([](auto& c) { c.scene.min_rooms = 0; }, "rooms");
  expect_error([](auto& c) { c.fragments_per_scene = 1; }, "fragments");
  expect_error([](auto& c) { c.fusion.frame_step = 100; }, "frame_step");
  expect_error([](auto& c) { c.overlap.min_overlap = 0.5; }, "min_overlap");
  expect_error([](auto& c) { c.sensor.max_incidence_deg = 120; }, "max_incidence");
  expect_error([](auto& c) { c.mesh_paths = {"/nonexistent/mesh.off"}; }, "not found");
  EXPECT_FALSE(fs::exists(fs::temp_directory_path() / "spherenet_never_written"));
}

// ------------------------------------------------------------------ furniture

// The table top height is drawn per table ([0.70, 0.78] m); the monitor and keyboard of a desk must stand on
// that top, not at a fixed height (floating above it or sunk into it).
TEST(SynthIndoor, DeskMonitorAndKeyboardStandOnTheTableTop) {
  const IndoorSceneConfig cfg;
  const MeshLibrary no_meshes;
  std::vector<float> tops;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    Geometry g;
    Rng rng(seed);
    std::map<std::string, int> counts;
    indoor::Builder builder(g, rng, cfg, no_meshes, counts);
    builder.desk(indoor::Frame{Eigen::Vector3f(1, 2, 0), 0.4 * seed}, 1.3, 0.7);
    // The table top is the shape with the largest footprint.
    int top = 0;
    auto footprint = [&](int i) {
      const Aabb& b = g.shape_bounds(i);
      return (b.hi.x() - b.lo.x()) * (b.hi.y() - b.lo.y());
    };
    for (int i = 1; i < static_cast<int>(g.size()); ++i)
      if (footprint(i) > footprint(top)) top = i;
    const Aabb& t = g.shape_bounds(top);
    tops.push_back(t.hi.z());
    int standing = 0;  // monitor foot, monitor pole, keyboard
    for (int i = 0; i < static_cast<int>(g.size()); ++i) {
      const Aabb& b = g.shape_bounds(i);
      if (i == top || b.center().z() < t.center().z()) continue;  // legs, apron, tower: under the top
      EXPECT_GE(b.lo.z(), t.hi.z() - 1e-3f) << "seed " << seed << ": shape " << i << " sinks into the top";
      if (std::fabs(b.lo.z() - t.hi.z()) < 1e-3f) ++standing;
    }
    EXPECT_GE(standing, 2) << "seed " << seed << ": nothing stands on the top at " << t.hi.z() << " m";
    ASSERT_EQ(builder.surfaces.size(), 1u);  // what clutter may use: the desk top itself
    EXPECT_NEAR(builder.surfaces[0].f.origin.z(), t.hi.z(), 1e-3);
  }
  EXPECT_GT(*std::max_element(tops.begin(), tops.end()) - *std::min_element(tops.begin(), tops.end()), 0.02f)
      << "the seeds should draw different table heights";
}
