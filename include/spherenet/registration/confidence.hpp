// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The confidence of a result: the probability that the alignment is right (rotation error under 15 deg and
// translation error under R, the support radius: 30 cm indoors), from the verdict's evidence by a logistic
// model fitted on synthetic pairs only (tools/fit_confidence.py; docs/results/confidence.md).
#include <spherenet/registration/trust.hpp>

#include <array>
#include <string>

namespace spherenet {

/// The model's inputs, each free of the data's scale (distances over the trust distance).
constexpr int kConfidenceFeatures = 7;
using ConfidenceFeatures = std::array<double, kConfidenceFeatures>;
/// Their names, as in the model file and the benchmark's pairs.csv (columns "cf_<name>").
const std::array<std::string, kConfidenceFeatures>& confidence_feature_names();

/// The features of one result's evidence; `inlier_distance` is the trust distance it was counted at.
ConfidenceFeatures confidence_features(const TrustEvidence& evidence, float inlier_distance);

/// Logistic regression on standardised features: p = 1 / (1 + exp(-(bias + sum_i weights_i (f_i - mean_i) /
/// scale_i))).
struct ConfidenceModel {
  ConfidenceFeatures mean{}, scale{}, weights{};
  double bias = 0.0;
  /// A result is trusted from this confidence on: the lowest at which the fitting pairs kept at least 99.8%
  /// precision, so that >= 99.5% holds on unseen ones.
  double threshold = 1.0;
  /// Nor is a result trusted whose inliers spread less than this many trust distances in their thinnest
  /// direction (2: R / 3): collinear or coplanar inliers do not fix a rigid motion, whatever their number.
  double min_spread = 0.0;
  double probability(const ConfidenceFeatures& features) const;
  /// threshold and min_spread applied to a result's confidence and evidence.
  bool trusts(double confidence, const TrustEvidence& evidence, float inlier_distance, double threshold) const;
};

/// The model for `descriptor` ("scnn" or "fpfh") in the text of a model file (as tools/fit_confidence.py
/// writes it); InputError when it is malformed or its features are not confidence_feature_names().
ConfidenceModel parse_confidence_model(const std::string& json_text, const std::string& descriptor);

/// The bundled model (models/confidence.json, built into the library) for "scnn" or "fpfh".
const ConfidenceModel& bundled_confidence_model(const std::string& descriptor);

}  // namespace spherenet
