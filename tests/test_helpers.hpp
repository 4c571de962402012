#pragma once
// Shared helpers for the GoogleTest suite: paths to real data and fixtures, synthetic shapes.
#include <spherenet/types.hpp>

#include <Eigen/Geometry>
#include <filesystem>
#include <random>
#include <string>
#include <unistd.h>

namespace spherenet::test {

inline std::string shared_dir() { return SPHERENET_SHARED_DIR; }
inline std::string source_dir() { return SPHERENET_SOURCE_DIR; }
inline std::string fixture_dir() { return SPHERENET_FIXTURE_DIR; }
inline std::string mini_dir() { return shared_dir() + "/benchmarks/3dmatch-mini"; }
inline std::string mini_fragment(int n) {
  return mini_dir() + "/fragments/7-scenes-redkitchen/cloud_bin_" + std::to_string(n) + ".ply";
}
inline bool exists(const std::string& p) { return std::filesystem::exists(p); }

/// A fresh, empty folder under the system temp dir, unique per test program (prefix) and process.
inline std::filesystem::path temp_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / ("spherenet_test_" + prefix + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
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

inline Points transform_points(const Points& pts, const Eigen::Matrix4d& T) {
  Points out;
  out.reserve(pts.size());
  const Eigen::Matrix4f Tf = T.cast<float>();
  for (const auto& p : pts) out.push_back(Tf.topLeftCorner<3, 3>() * p + Tf.topRightCorner<3, 1>());
  return out;
}

}  // namespace spherenet::test
