// SPDX-License-Identifier: BSD-3-Clause
// The verdict's evidence, the confidence model and the FPFH pair feature that replaced libpcl_features' own.
#include <spherenet/registration/confidence.hpp>
#include <spherenet/types.hpp>

#include "features/pair_feature.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <pcl/features/pfh_tools.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

namespace spherenet {
namespace {

Eigen::Vector4f random_unit(std::mt19937& rng) {
  std::normal_distribution<float> g;
  Eigen::Vector4f v(g(rng), g(rng), g(rng), 0.f);
  v.head<3>().normalize();
  return v;
}

TEST(PairFeature, EqualsPclsPairFeatureBitForBit) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector4f p1(u(rng), u(rng), u(rng), 1.f), p2(u(rng), u(rng), u(rng), 1.f);
    const Eigen::Vector4f n1 = random_unit(rng), n2 = random_unit(rng);
    float f[4];
    const bool pcl_ok = pcl::computePairFeatures(p1, n1, p2, n2, f[0], f[1], f[2], f[3]);
    PairFeature ours;
    ASSERT_EQ(darboux_pair_feature(p1, n1, p2, n2, ours), pcl_ok);
    ASSERT_EQ(ours.theta, f[0]) << k;
    ASSERT_EQ(ours.alpha, f[1]) << k;
    ASSERT_EQ(ours.phi, f[2]) << k;
    ASSERT_EQ(ours.distance, f[3]) << k;
  }
}

TEST(PairFeature, DegeneratePairsAreZero) {
  const Eigen::Vector4f p(1.f, 2.f, 3.f, 1.f), n(0.f, 0.f, 1.f, 0.f);
  PairFeature f;
  EXPECT_FALSE(darboux_pair_feature(p, n, p, n, f));  // the same point
  EXPECT_EQ(f.distance, 0.f);
  const Eigen::Vector4f above(1.f, 2.f, 4.f, 1.f);  // the line along both normals
  EXPECT_FALSE(darboux_pair_feature(p, n, above, n, f));
  EXPECT_EQ(f.theta, 0.f);
  // Both normals across the line (x), at right angles to each other: the frame v = line x n1 = -y, so
  // alpha = v . n2 = -1, phi = 0, theta = atan2(0, 0) = 0.
  const Eigen::Vector4f side(2.f, 2.f, 3.f, 1.f), ny(0.f, 1.f, 0.f, 0.f);
  EXPECT_TRUE(darboux_pair_feature(p, n, side, ny, f));
  EXPECT_FLOAT_EQ(f.alpha, -1.f);
  EXPECT_FLOAT_EQ(f.phi, 0.f);
  EXPECT_FLOAT_EQ(f.distance, 1.f);
  EXPECT_FLOAT_EQ(f.theta, 0.f);
}

Eigen::Matrix4d turned_about_z(double deg) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

TEST(TrustEvidence, CountsTheBestRivalPoseButNotNearCopiesOfTheResult) {
  // 50 matches agree with the identity, 20 others with a quarter turn; a 1-degree turn moves the 50 by at most
  // 2.5 cm (within the 5 cm trust distance) but is the same pose, so it is no rival.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points source, target;
  Correspondences matches;
  const Eigen::Matrix4d quarter = turned_about_z(90.0);
  for (int i = 0; i < 70; ++i) {
    const Point p(u(rng), u(rng), u(rng));
    source.push_back(p);
    target.push_back(i < 50 ? p : Point((quarter.topLeftCorner<3, 3>() * p.cast<double>()).cast<float>()));
    matches.push_back({i, i, 0.f});
  }
  EvidenceContext context;
  context.rivals = {turned_about_z(1.0), quarter};
  const TrustEvidence e = trust_evidence(source, target, matches, Eigen::Matrix4d::Identity(), 0.05f, context);
  EXPECT_EQ(e.inliers, 50);
  EXPECT_DOUBLE_EQ(e.inlier_ratio, 50.0 / 70.0);
  EXPECT_EQ(e.rival_inliers, 20);
  EXPECT_GT(e.flatness, 0.5);  // a cube's points spread alike in all directions
  EXPECT_DOUBLE_EQ(e.free_space_share, -1.0);
  context.rivals = {turned_about_z(1.0)};
  EXPECT_EQ(trust_evidence(source, target, matches, Eigen::Matrix4d::Identity(), 0.05f, context).rival_inliers, 0);
}

TEST(TrustEvidence, InliersOnOnePlaneAreFlat) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Points points;
  Correspondences matches;
  for (int i = 0; i < 40; ++i) {
    points.emplace_back(u(rng), u(rng), 0.f);  // a floor
    matches.push_back({i, i, 0.f});
  }
  const TrustEvidence e = trust_evidence(points, points, matches, Eigen::Matrix4d::Identity(), 0.05f);
  EXPECT_EQ(e.inliers, 40);
  EXPECT_LT(e.spread, 1e-6);
  EXPECT_LT(e.flatness, 1e-6);
  EXPECT_EQ(e.rival_inliers, 0);
}

// Evidence of `inliers` matches; the surfaces agree (or not: `surfaces_agree` false) as they do for right (wrong)
// poses of the synthetic fitting pairs.
TrustEvidence evidence(int inliers, double ratio, double spread, bool surfaces_agree = true) {
  TrustEvidence e;
  e.inliers = inliers;
  e.inlier_ratio = ratio;
  e.spread = spread;
  e.flatness = 0.3;
  e.free_space_share = surfaces_agree ? 0.01 : 0.2;
  e.surface.on = surfaces_agree ? 0.6 : 0.1;
  e.surface.tight = surfaces_agree ? 0.9 : 0.5;
  e.surface.constraint = surfaces_agree ? 0.05 : 1e-4;
  e.surface.spread = surfaces_agree ? 6.0 : 1.0;
  e.surface.free_space = surfaces_agree ? 0.01 : 0.2;
  return e;
}

TEST(Confidence, BundledModelsLoadAndGrowWithTheEvidence) {
  for (const std::string descriptor : {"scnn", "fpfh"}) {
    const ConfidenceModel& m = bundled_confidence_model(descriptor);
    EXPECT_GE(m.threshold, 0.5) << descriptor;
    EXPECT_LE(m.threshold, 1.0) << descriptor;
    // Cycles confirm results from a looser bar (the target precision's), never from below an even chance.
    EXPECT_GE(m.corroboration_threshold, 0.5) << descriptor;
    EXPECT_LT(m.corroboration_threshold, m.threshold) << descriptor;
    const double weak = m.probability(confidence_features(evidence(8, 0.01, 0.02, false), 0.05f));
    const double strong = m.probability(confidence_features(evidence(400, 0.3, 0.4), 0.05f));
    EXPECT_LT(weak, m.threshold) << descriptor;
    EXPECT_GE(strong, m.threshold) << descriptor;
    EXPECT_GE(weak, 0.0);
    EXPECT_LE(strong, 1.0);
  }
}

TEST(Confidence, SurfacesThatAgreeOnOnePlaneAreNeverTrusted) {
  // The bundled models keep a minimum spread of the agreeing surface whatever the confidence.
  const auto& names = confidence_feature_names();
  const int spread_index =
      static_cast<int>(std::find(names.begin(), names.end(), "log_surface_spread") - names.begin());
  for (const std::string descriptor : {"scnn", "fpfh"}) {
    const ConfidenceModel& m = bundled_confidence_model(descriptor);
    double minimum = -1.0;
    for (const auto& [index, value] : m.minimums)
      if (index == spread_index) minimum = std::exp(value) - 1e-3;  // in trust distances
    ASSERT_GT(minimum, 0.0) << descriptor;
    const auto features = [](double spread) {
      TrustEvidence e = evidence(400, 0.3, 0.4);
      e.surface.spread = spread;
      return confidence_features(e, 0.05f);
    };
    EXPECT_TRUE(m.trusts(1.0, features(1.1 * minimum), m.threshold)) << descriptor;
    EXPECT_FALSE(m.trusts(1.0, features(0.9 * minimum), m.threshold)) << descriptor;
    EXPECT_FALSE(m.trusts(m.threshold - 1e-9, features(6.0), m.threshold)) << descriptor;
    // Nor are fewer than 10 matches, however widely they spread.
    EXPECT_TRUE(m.trusts(1.0, confidence_features(evidence(10, 0.3, 0.4), 0.05f), m.threshold)) << descriptor;
    EXPECT_FALSE(m.trusts(1.0, confidence_features(evidence(9, 0.3, 0.4), 0.05f), m.threshold)) << descriptor;
  }
}

TEST(Confidence, FeaturesAreFreeOfScale) {
  // The same evidence 10x larger (spread and trust distance): the same features.
  TrustEvidence small = evidence(50, 0.1, 0.08), large = small;
  large.spread *= 10.0;
  const ConfidenceFeatures a = confidence_features(small, 0.05f), b = confidence_features(large, 0.5f);
  for (int i = 0; i < kConfidenceFeatures; ++i) EXPECT_NEAR(a[i], b[i], 1e-6) << confidence_feature_names()[i];
}

TEST(Confidence, ModelTextIsChecked) {
  // One tree over two features (a split on log_inliers at 1: log-odds -log 3 or +log 3), a minimum on a third.
  const std::string good = R"({"features": ["log_inliers", "surface_tight"],
    "fpfh": {"trees": [[[0, 1.0, 1, 2, 0], [-1, 0, 0, 0, -1.0986122886681098], [-1, 0, 0, 0, 1.0986122886681098]]],
             "bias": 0, "threshold": 0.9, "minimums": {"log_spread": 0.5}}})";
  const ConfidenceModel m = parse_confidence_model(good, "fpfh");
  ConfidenceFeatures f{};
  EXPECT_NEAR(m.probability(f), 0.25, 1e-12);
  f[0] = 1.5;
  EXPECT_NEAR(m.probability(f), 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(m.threshold, 0.9);
  EXPECT_DOUBLE_EQ(m.corroboration_threshold, 0.9);  // none in the file: the threshold
  f[2] = 0.49;                                       // log_spread below its minimum
  EXPECT_FALSE(m.trusts(1.0, f, 0.9));
  f[2] = 0.5;
  EXPECT_TRUE(m.trusts(1.0, f, 0.9));
  EXPECT_FALSE(m.trusts(0.89, f, 0.9));
  EXPECT_THROW(parse_confidence_model(good, "scnn"), InputError);  // no such descriptor
  // A descriptor's own features replace the file's.
  const ConfidenceModel own = parse_confidence_model(
      R"({"features": ["log_inliers"], "scnn": {"features": ["surface_tight"], "trees": [[[-1, 0, 0, 0, 0]]],
          "bias": 0, "threshold": 0.5}})",
      "scnn");
  ASSERT_EQ(own.used.size(), 1u);
  EXPECT_DOUBLE_EQ(parse_confidence_model(R"({"scnn": {"features": [], "trees": [], "bias": 0, "threshold": 0.9,
                                                        "corroboration_threshold": 0.7}})",
                                          "scnn")
                       .corroboration_threshold,
                   0.7);
  EXPECT_EQ(confidence_feature_names()[static_cast<std::size_t>(own.used[0])], "surface_tight");
  EXPECT_THROW(parse_confidence_model("{", "fpfh"), InputError);
  const auto broken = [&good](const std::string& from, const std::string& to) {
    std::string text = good;
    text.replace(text.find(from), from.size(), to);
    return text;
  };
  EXPECT_THROW(parse_confidence_model(broken("surface_tight", "surface_tite"), "fpfh"), InputError);
  EXPECT_THROW(parse_confidence_model(broken("[0, 1.0, 1, 2, 0]", "[2, 1.0, 1, 2, 0]"), "fpfh"), InputError);
  EXPECT_THROW(parse_confidence_model(broken("[0, 1.0, 1, 2, 0]", "[0, 1.0, 0, 2, 0]"), "fpfh"), InputError);
  EXPECT_THROW(parse_confidence_model(broken("[0, 1.0, 1, 2, 0]", "[0, 1.0, 1, 2]"), "fpfh"), InputError);
  EXPECT_THROW(parse_confidence_model(broken("\"log_spread\"", "\"spread\""), "fpfh"), InputError);
  EXPECT_THROW(parse_confidence_model(
                   broken("\"threshold\": 0.9", "\"threshold\": 0.9, \"corroboration_threshold\": \"low\""), "fpfh"),
               InputError);
}

}  // namespace
}  // namespace spherenet
