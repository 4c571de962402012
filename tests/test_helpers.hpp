// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Shared helpers for the GoogleTest suite: paths to real data and fixtures, synthetic shapes.
#include <spherenet/types.hpp>
#include <spherenet/util/random.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sstream>
#include <random>
#include <string>
#include <unistd.h>

/// Skips the test for missing real data (../shared, the bundled model), or fails it under
/// SPHERENET_REQUIRE_DATA=1. `message` may be a stream expression: "x not found at " << path.
#define SPHERENET_MISSING_DATA(message)                         \
  do {                                                          \
    if (::spherenet::test::data_required()) {                   \
      GTEST_FAIL() << "[SPHERENET_REQUIRE_DATA=1] " << message; \
    } else {                                                    \
      GTEST_SKIP() << message;                                  \
    }                                                           \
  } while (0)

namespace spherenet::test {

inline std::string shared_dir() { return SPHERENET_SHARED_DIR; }
inline std::string source_dir() { return SPHERENET_SOURCE_DIR; }
inline std::string fixture_dir() { return SPHERENET_FIXTURE_DIR; }
inline std::string mini_dir() { return shared_dir() + "/benchmarks/3dmatch-mini"; }
inline std::string mini_fragment(int n) {
  return mini_dir() + "/fragments/7-scenes-redkitchen/cloud_bin_" + std::to_string(n) + ".ply";
}
inline bool exists(const std::string& p) { return std::filesystem::exists(p); }

/// SPHERENET_REQUIRE_DATA=1 (set by .ci/run): a test whose real data is missing fails instead of skipping,
/// so CI cannot pass without the real-data checks.
inline bool data_required() {
  const char* v = std::getenv("SPHERENET_REQUIRE_DATA");
  return v != nullptr && std::string(v) == "1";
}

/// A fresh, empty folder under the system temp dir, unique per test program (prefix) and process.
inline std::filesystem::path temp_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                  ("spherenet_test_" + prefix + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// The whole file as bytes (empty if unreadable).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Expects every regular file under `a` to exist under `b` with identical bytes; returns how many
/// files were compared (determinism tests: same seed -> same files).
inline int expect_identical_trees(const std::filesystem::path& a, const std::filesystem::path& b) {
  int files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const std::filesystem::path rel = std::filesystem::relative(e.path(), a);
    if (!std::filesystem::exists(b / rel)) {
      ADD_FAILURE() << rel << " missing in " << b;
      continue;
    }
    EXPECT_EQ(slurp(e.path()), slurp(b / rel)) << rel;
    ++files;
  }
  return files;
}

/// A uniformly random rotation (quaternion from normalised Gaussian 4-vector).
inline Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

inline Eigen::Matrix4d random_rigid(std::mt19937_64& rng, double max_translation) {
  std::uniform_real_distribution<double> u(-max_translation, max_translation);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = random_rotation(rng);
  T.topRightCorner<3, 1>() = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}

/// A turn of `yaw_deg` about z, then the translation t.
inline Eigen::Matrix4d yaw_motion(double yaw_deg, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.topRightCorner<3, 1>() = t;
  return T;
}

inline Point transform_point(const Eigen::Matrix4d& T, const Point& p) {
  return T.topLeftCorner<3, 3>().cast<float>() * p + T.topRightCorner<3, 1>().cast<float>();
}

inline Points transform_points(const Points& pts, const Eigen::Matrix4d& T) {
  Points out;
  out.reserve(pts.size());
  const Eigen::Matrix4f Tf = T.cast<float>();
  for (const auto& p : pts) out.push_back(Tf.topLeftCorner<3, 3>() * p + Tf.topRightCorner<3, 1>());
  return out;
}

/// A 1 m x 1 m plane z = 0 sampled every `spacing` m at cell centres (no point on a 5 cm voxel border), with
/// every round(1 / stray_ratio)-th point displaced by N(0, sigma^2) per coordinate (the paper's Noise 3 shape).
inline Points plane_with_strays(float spacing, double stray_ratio, double sigma, std::uint64_t seed) {
  Points p;
  const int n = static_cast<int>(std::lround(1.0 / spacing));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) p.emplace_back((i + 0.5f) * spacing, (j + 0.5f) * spacing, 0.f);
  if (stray_ratio <= 0.0) return p;
  Rng rng(seed);
  const auto stride = static_cast<std::size_t>(std::lround(1.0 / stray_ratio));
  for (std::size_t i = 0; i < p.size(); i += stride)
    for (int k = 0; k < 3; ++k) p[i][k] += static_cast<float>(sigma * rng.normal());
  return p;
}

}  // namespace spherenet::test
