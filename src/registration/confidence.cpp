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

std::vector<double> numbers(const nlohmann::json& values, std::size_t n, const std::string& what) {
  if (!values.is_array() || values.size() != n)
    throw InputError("confidence model: " + what + " needs " + std::to_string(n) + " numbers, one per feature");
  return values.get<std::vector<double>>();
}

ConfidenceModel parse_model(const nlohmann::json& doc, const std::string& descriptor) {
  ConfidenceModel model;
  for (const auto& name : doc.at("features")) model.used.push_back(feature_index(name.get<std::string>()));
  const nlohmann::json& m = doc.at(descriptor);
  const std::size_t n = model.used.size();
  model.mean = numbers(m.at("mean"), n, "mean");
  model.scale = numbers(m.at("scale"), n, "scale");
  model.weights = numbers(m.at("weights"), n, "weights");
  model.bias = m.at("bias").get<double>();
  model.threshold = m.at("threshold").get<double>();
  const nlohmann::json minimums = m.value("minimums", nlohmann::json::object());
  for (const auto& [name, value] : minimums.items())
    model.minimums.emplace_back(feature_index(name), value.get<double>());
  for (const double s : model.scale)
    if (!(s > 0.0)) throw InputError("confidence model: every scale must be positive");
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
                                                                     "log_surface_constraint"};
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
          std::log(std::max(0.0, e.surface.constraint) + 1e-4)};
}

double ConfidenceModel::probability(const ConfidenceFeatures& f) const {
  double z = bias;
  for (std::size_t k = 0; k < used.size(); ++k)
    z += weights[k] * (f[static_cast<std::size_t>(used[k])] - mean[k]) / scale[k];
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
