// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Synthetic low-overlap correspondence sets shared by the graph-estimator tests (SC2, MAC).
#include <spherenet/registration/ransac.hpp>
#include <spherenet/registration/registrar.hpp>

#include "test_helpers.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <utility>

namespace spherenet::test {

struct Synthetic {
  Points source, target;
  Correspondences corr;
  Eigen::Matrix4d T;
  int inliers = 0;
};

inline Point transformed(const Eigen::Matrix4d& T, const Point& p) {
  return T.topLeftCorner<3, 3>().cast<float>() * p + T.topRightCorner<3, 1>().cast<float>();
}

// A low-overlap pair: n correspondences among keypoints in a 4 m box; the first `inliers` of them lie in
// a `region` m cube (the overlap) and agree with T up to 5 mm noise, the rest pair random points.
// Inliers get descriptor distance 0.5, outliers 0.5 too unless `outlier_distance` says otherwise.
inline Synthetic make_low_overlap(int n, int inliers, float region, std::uint64_t seed, float inlier_distance = 0.5f,
                                  float outlier_distance = 0.5f) {
  std::mt19937_64 rng(seed);
  Synthetic s;
  s.T = test::random_rigid(rng, 2.0);
  s.inliers = inliers;
  std::uniform_real_distribution<float> box(-2.f, 2.f), cube(-region / 2, region / 2);
  std::normal_distribution<float> noise(0.f, 0.005f);
  for (int i = 0; i < n; ++i) {
    if (i < inliers) {
      const Point p(cube(rng) + 1.f, cube(rng) - 0.5f, cube(rng));
      s.source.push_back(p);
      s.target.push_back(transformed(s.T, p) + Point(noise(rng), noise(rng), noise(rng)));
    } else {
      s.source.push_back(Point(box(rng), box(rng), box(rng)));
      s.target.push_back(transformed(s.T, Point(box(rng), box(rng), box(rng))));
    }
    s.corr.push_back({i, i, i < inliers ? inlier_distance : outlier_distance});
  }
  return s;
}

// Degenerate inputs. Every correspondence agrees with motion A (the first na) or motion B (the next nb),
// no outliers, points in a 2 m box.
inline Synthetic make_two_motions(std::mt19937_64& rng, const Eigen::Matrix4d& A, const Eigen::Matrix4d& B, int na,
                                  int nb) {
  Synthetic s;
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (int i = 0; i < na + nb; ++i) {
    const Point p(u(rng), u(rng), u(rng));
    s.source.push_back(p);
    s.target.push_back(transformed(i < na ? A : B, p));
    s.corr.push_back({i, i, 0.f});
  }
  return s;
}

// n exact correspondences under T, all on one line (the rotation about it is not determined).
inline Synthetic make_collinear(std::mt19937_64& rng, const Eigen::Matrix4d& T, int n) {
  Synthetic s;
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  const Point dir = Point(1.f, 2.f, -0.5f).normalized();
  for (int i = 0; i < n; ++i) {
    const Point p = dir * u(rng) + Point(0.3f, -0.2f, 0.1f);
    s.source.push_back(p);
    s.target.push_back(transformed(T, p));
    s.corr.push_back({i, i, 0.f});
  }
  return s;
}

inline double rotation_error_deg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d d = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(d).angle() * 180.0 / M_PI;
}
inline double translation_error(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
}
inline bool close_to(const Eigen::Matrix4d& est, const Eigen::Matrix4d& T) {
  return rotation_error_deg(est, T) < 1.0 && translation_error(est, T) < 0.02;
}

// The baseline the graph estimators are held against: PCL RANSAC with its default 50k iterations over the
// same correspondences, three seeds; how many of the runs found the pose.
inline int ransac_runs_finding_the_pose(const Synthetic& s, int* runs) {
  const RansacConfig rc;
  EXPECT_EQ(rc.max_iterations, 50000);
  int found = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const RansacResult r = estimate_rigid_ransac(s.source, s.target, s.corr, rc, seed);
    ++*runs;
    if (r.converged && close_to(r.T_target_source, s.T)) ++found;
  }
  return found;
}

// Features whose mutual matches are exactly (i, i): row i of both descriptor matrices is the same random
// unit vector, so the Registrar's matcher reproduces the synthetic correspondence list.
inline std::pair<Features, Features> as_features(const Synthetic& s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0.f, 1.f);
  Features a, b;
  a.keypoints = s.source;
  b.keypoints = s.target;
  a.descriptors.resize(static_cast<Eigen::Index>(s.source.size()), 32);
  for (Eigen::Index i = 0; i < a.descriptors.rows(); ++i) {
    for (Eigen::Index k = 0; k < 32; ++k) a.descriptors(i, k) = g(rng);
    a.descriptors.row(i).normalize();
  }
  b.descriptors = a.descriptors;
  return {a, b};
}

}  // namespace spherenet::test
