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

ConfidenceFeatures feature_array(const nlohmann::json& values, const std::string& what) {
  if (!values.is_array() || values.size() != kConfidenceFeatures)
    throw InputError("confidence model: " + what + " needs " + std::to_string(kConfidenceFeatures) + " numbers");
  ConfidenceFeatures out{};
  for (int i = 0; i < kConfidenceFeatures; ++i) out[static_cast<std::size_t>(i)] = values.at(i).get<double>();
  return out;
}

}  // namespace

const std::array<std::string, kConfidenceFeatures>& confidence_feature_names() {
  static const std::array<std::string, kConfidenceFeatures> names = {
      "log_inliers", "log_inlier_ratio", "log_spread",       "flatness",
      "rival_share", "free_space_share", "free_space_scored"};
  return names;
}

ConfidenceFeatures confidence_features(const TrustEvidence& e, float inlier_distance) {
  // Logarithms where the evidence grows by factors (counts, ratios, extents); small floors keep empty
  // evidence finite.
  const double scored = e.free_space_share >= 0.0 ? 1.0 : 0.0;
  return {std::log1p(static_cast<double>(e.inliers)),
          std::log(e.inlier_ratio + 1e-3),
          std::log(e.spread / static_cast<double>(inlier_distance) + 1e-3),
          e.flatness,
          std::min(2.0, static_cast<double>(e.rival_inliers) / std::max(1, e.inliers)),
          scored * e.free_space_share,
          scored};
}

double ConfidenceModel::probability(const ConfidenceFeatures& f) const {
  double z = bias;
  for (std::size_t i = 0; i < f.size(); ++i) z += weights[i] * (f[i] - mean[i]) / scale[i];
  return 1.0 / (1.0 + std::exp(-z));
}

bool ConfidenceModel::trusts(double confidence, const TrustEvidence& e, float inlier_distance, double at) const {
  return confidence >= at && e.spread >= min_spread * static_cast<double>(inlier_distance);
}

ConfidenceModel parse_confidence_model(const std::string& json_text, const std::string& descriptor) {
  try {
    const nlohmann::json doc = nlohmann::json::parse(json_text);
    const auto& names = confidence_feature_names();
    if (doc.at("features") != nlohmann::json(std::vector<std::string>(names.begin(), names.end())))
      throw InputError("confidence model: its features are not the library's (" + doc.at("features").dump() + ")");
    const nlohmann::json& m = doc.at(descriptor);
    ConfidenceModel model;
    model.mean = feature_array(m.at("mean"), "mean");
    model.scale = feature_array(m.at("scale"), "scale");
    model.weights = feature_array(m.at("weights"), "weights");
    model.bias = m.at("bias").get<double>();
    model.threshold = m.at("threshold").get<double>();
    model.min_spread = m.value("min_spread", 0.0);
    for (const double s : model.scale)
      if (!(s > 0.0)) throw InputError("confidence model: every scale must be positive");
    return model;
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
