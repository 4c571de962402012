// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/confidence.hpp>

#include <spherenet/types.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

namespace spherenet {

extern const char* const kBundledConfidenceModel;  // models/confidence.json (generated source)

namespace {

int feature_index(const std::string& name) {
  const auto& names = confidence_feature_names();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw InputError("confidence model: unknown feature '" + name + "'");
  return static_cast<int>(it - names.begin());
}

// A tree as the model file holds it: a list of nodes [feature, threshold, left, right, value] (feature -1: a
// leaf), its root first; every split must point at later nodes, so that evaluation ends.
std::vector<ConfidenceModel::Node> parse_tree(const nlohmann::json& nodes, std::size_t num_features) {
  if (!nodes.is_array() || nodes.empty()) throw InputError("confidence model: a tree needs nodes");
  std::vector<ConfidenceModel::Node> tree;
  for (const auto& n : nodes) {
    if (!n.is_array() || n.size() != 5)
      throw InputError("confidence model: a node is [feature, threshold, left, right, value]");
    ConfidenceModel::Node node{n[0].get<int>(), n[1].get<double>(), n[2].get<int>(), n[3].get<int>(),
                               n[4].get<double>()};
    const int here = static_cast<int>(tree.size()), size = static_cast<int>(nodes.size());
    if (node.feature >= static_cast<int>(num_features) ||
        (node.feature >= 0 && !(node.left > here && node.left < size && node.right > here && node.right < size)))
      throw InputError("confidence model: a node names a feature or a child the model does not have");
    tree.push_back(node);
  }
  return tree;
}

ConfidenceModel parse_model(const nlohmann::json& doc, const std::string& descriptor) {
  ConfidenceModel model;
  const nlohmann::json& m = doc.at(descriptor);
  // Each descriptor's model may use its own features; else the file's.
  const nlohmann::json& features = m.contains("features") ? m.at("features") : doc.at("features");
  for (const auto& name : features) model.used.push_back(feature_index(name.get<std::string>()));
  for (const auto& tree : m.at("trees")) model.trees.push_back(parse_tree(tree, model.used.size()));
  model.bias = m.at("bias").get<double>();
  model.threshold = m.at("threshold").get<double>();
  model.corroboration_threshold = m.value("corroboration_threshold", model.threshold);
  const nlohmann::json minimums = m.value("minimums", nlohmann::json::object());
  for (const auto& [name, value] : minimums.items())
    model.minimums.emplace_back(feature_index(name), value.get<double>());
  return model;
}

}  // namespace

const std::array<std::string, kConfidenceFeatures>& confidence_feature_names() {
  static const std::array<std::string, kConfidenceFeatures> names = {"log_inliers",
                                                                     "log_inlier_ratio",
                                                                     "log_spread",
                                                                     "flatness",
                                                                     "rival_share",
                                                                     "free_space_share",
                                                                     "free_space_scored",
                                                                     "rival_margin",
                                                                     "surface_on",
                                                                     "surface_tight",
                                                                     "surface_scored",
                                                                     "surface_free_space",
                                                                     "surface_free_space_scored",
                                                                     "log_surface_constraint",
                                                                     "log_surface_spread"};
  return names;
}

ConfidenceFeatures confidence_features(const TrustEvidence& e, float inlier_distance) {
  // Logarithms where the evidence grows by factors (counts, ratios, extents); small floors keep empty
  // evidence finite.
  // Evidence that was not scored enters as 0 with its flag 0.
  const double scored = e.free_space_share >= 0.0 ? 1.0 : 0.0;
  const double surface_scored = e.surface.on >= 0.0 ? 1.0 : 0.0;
  const double surface_free_scored = e.surface.free_space >= 0.0 ? 1.0 : 0.0;
  const double inliers = static_cast<double>(e.inliers), floor = std::max(1.0, inliers);
  // rivals over the winner, and the winner's lead in log counts over the best far rival, both capped (a
  // rival counted at twice the winner's inliers is as bad as any)
  const double near_share = std::min(2.0, e.rival_inliers / floor);
  const double margin =
      std::min(3.0, std::log1p(inliers) - std::log1p(std::min<double>(e.far_rival_inliers, 2.0 * floor)));
  return {std::log1p(static_cast<double>(e.inliers)),
          std::log(e.inlier_ratio + 1e-3),
          std::log(e.spread / static_cast<double>(inlier_distance) + 1e-3),
          e.flatness,
          near_share,
          scored * e.free_space_share,
          scored,
          margin,
          surface_scored * e.surface.on,
          surface_scored * std::max(0.0, e.surface.tight),
          surface_scored,
          surface_free_scored * e.surface.free_space,
          surface_free_scored,
          std::log(std::max(0.0, e.surface.constraint) + 1e-4),
          std::log(std::max(0.0, e.surface.spread) + 1e-3)};
}

double ConfidenceModel::probability(const ConfidenceFeatures& f) const {
  double z = bias;
  for (const std::vector<Node>& tree : trees) {
    std::size_t k = 0;
    while (tree[k].feature >= 0)
      k = static_cast<std::size_t>(f[static_cast<std::size_t>(used[static_cast<std::size_t>(tree[k].feature)])] <=
                                           tree[k].threshold
                                       ? tree[k].left
                                       : tree[k].right);
    z += tree[k].value;
  }
  return 1.0 / (1.0 + std::exp(-z));
}

bool ConfidenceModel::trusts(double confidence, const ConfidenceFeatures& f, double at) const {
  if (!(confidence >= at)) return false;
  for (const auto& [index, minimum] : minimums)
    if (f[static_cast<std::size_t>(index)] < minimum) return false;
  return true;
}

ConfidenceModel parse_confidence_model(const std::string& json_text, const std::string& descriptor) {
  try {
    return parse_model(nlohmann::json::parse(json_text), descriptor);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("confidence model: ") + e.what());
  }
}

const ConfidenceModel& bundled_confidence_model(const std::string& descriptor) {
  static std::mutex mutex;
  static std::map<std::string, ConfidenceModel> models;
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = models.find(descriptor);
  if (it == models.end())
    it = models.emplace(descriptor, parse_confidence_model(kBundledConfidenceModel, descriptor)).first;
  return it->second;
}

}  // namespace spherenet
