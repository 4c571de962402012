// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The confidence of a result: the probability that the alignment is right (rotation error under 15 deg and
// translation error under R, the support radius: 30 cm indoors), from the verdict's evidence by boosted trees
// fitted on synthetic pairs only (tools/fit_confidence.py; docs/results/confidence.md).
#include <spherenet/registration/trust.hpp>

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace spherenet {

/// The evidence features a model may use, each free of the data's scale (distances over the trust distance).
constexpr int kConfidenceFeatures = 15;
using ConfidenceFeatures = std::array<double, kConfidenceFeatures>;
/// Their names, as in the model file and the benchmark's pairs.csv (columns "cf_<name>").
const std::array<std::string, kConfidenceFeatures>& confidence_feature_names();

/// The features of one result's evidence; `inlier_distance` is the trust distance it was counted at.
ConfidenceFeatures confidence_features(const TrustEvidence& evidence, float inlier_distance);

/// Boosted regression trees over the model's own choice of features (`used`, indices into
/// confidence_feature_names()): p = 1 / (1 + exp(-(bias + the sum of every tree's leaf))). Small trees let the
/// evidence interact (a close rival matters where the surfaces overlap little) where a logistic regression
/// would weigh each feature alike everywhere.
struct ConfidenceModel {
  /// One node of a tree: a split (feature k of `used`: left when f <= threshold) or, with feature -1, a leaf.
  struct Node {
    int feature = -1;
    double threshold = 0.0;
    int left = 0, right = 0;  ///< node indices within the tree
    double value = 0.0;       ///< a leaf's addition to the log-odds
  };
  std::vector<int> used;
  std::vector<std::vector<Node>> trees;  ///< each tree's nodes, its root first
  double bias = 0.0;
  /// A result is trusted from this confidence on: the lowest at which the fitting pairs kept at least 99.8%
  /// precision, so that >= 99.5% holds on unseen ones, and above every fitting negative pair's confidence.
  double threshold = 1.0;
  /// A looser bar for results that more evidence must confirm (cycles of a multiway scene): the lowest
  /// confidence at which the fitting pairs kept the target precision, 99.5% (the model file's
  /// "corroboration_threshold"; `threshold` where the file has none).
  double corroboration_threshold = 1.0;
  /// Nor is a result trusted where one of these features is below its minimum (index, value), whatever its
  /// confidence: e.g. surfaces that agree over less than R / 3 in their thinnest direction (one wall or one
  /// floor does not fix a rigid motion, whatever the number of matches on it).
  std::vector<std::pair<int, double>> minimums;
  double probability(const ConfidenceFeatures& features) const;
  /// `threshold` (the model's, or the user's) and the minimums applied to a result.
  bool trusts(double confidence, const ConfidenceFeatures& features, double threshold) const;
};

/// The model for `descriptor` ("scnn" or "fpfh") in the text of a model file (as tools/fit_confidence.py
/// writes it: the descriptor's "features", else the file's); InputError when it is malformed or names a feature
/// confidence_feature_names() does not have.
ConfidenceModel parse_confidence_model(const std::string& json_text, const std::string& descriptor);

/// The bundled model (models/confidence.json, built into the library) for "scnn" or "fpfh".
const ConfidenceModel& bundled_confidence_model(const std::string& descriptor);

}  // namespace spherenet
