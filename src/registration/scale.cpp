// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/scale.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

namespace spherenet {
namespace {

// R = kAutoGain * S^kAutoPower (S, R in metres), through two anchors on synthetic data only: the median
// extent of our indoor validation fragments (3.8 m) -> 0.30 m, the radius the default model was trained
// at, and a synthetic 64-beam LiDAR scan (42 m) -> 2.0 m, the paper's KITTI radius. (A first rule,
// 0.14 S^0.6, gave 1.3 m there, and a synthetic street sequence registered 29% / 7% (SCNN / FPFH) at 1.3 m
// against 50% / 79% at 2.0 m.)
constexpr double kAutoGain = 0.104;
constexpr double kAutoPower = 0.8;
constexpr double kSnapFactor = 2.0;
// Sampling the percentiles from at most this many points keeps the estimate O(1) per cloud.
constexpr std::size_t kExtentSamples = 200000;

std::string format_metres(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, v >= 1.0 ? "%.2f m" : "%.3f m", v);
  return buf;
}

template <typename Cloud>
double robust_extent_of(const Cloud& cloud) {
  if (cloud.size() < 2) return 0.0;
  const std::size_t step = std::max<std::size_t>(1, cloud.size() / kExtentSamples);
  double diagonal2 = 0.0;
  std::vector<double> axis;
  axis.reserve(cloud.size() / step + 1);
  for (int k = 0; k < 3; ++k) {
    axis.clear();
    for (std::size_t i = 0; i < cloud.size(); i += step) axis.push_back(cloud[i][k]);
    const auto at = [&](double q) {
      const std::size_t n = static_cast<std::size_t>(q * static_cast<double>(axis.size() - 1));
      std::nth_element(axis.begin(), axis.begin() + static_cast<std::ptrdiff_t>(n), axis.end());
      return axis[n];
    };
    const double lo = at(0.05), hi = at(0.95);
    diagonal2 += (hi - lo) * (hi - lo);
  }
  return std::sqrt(diagonal2);
}

}  // namespace

void apply_radius(RegistrarConfig& config, float radius) {
  if (!(radius > 0.f) || !std::isfinite(radius)) throw InputError("the support radius must be a positive number (m)");
  // Each default is set for kReferenceRadius; scaling it (rather than dividing R by the ratio) gives
  // exactly the defaults at R = 0.30 m, so a 3DMatch-scale run is bit for bit the run without a scale.
  const float s = radius / kReferenceRadius;
  config.radius = radius;
  config.ransac.inlier_threshold = RansacConfig{}.inlier_threshold * s;
  config.fpfh.voxel_size = FpfhConfig{}.voxel_size * s;
  config.keypoint_voxel_size = RegistrarConfig{}.keypoint_voxel_size * s;
  config.icp.voxel_size = IcpConfig{}.voxel_size * s;
  config.icp.max_correspondence_distance = IcpConfig{}.max_correspondence_distance * s;
  config.trust.inlier_distance = TrustRule{}.inlier_distance * s;
  config.verify.same_translation = VerifyConfig{}.same_translation * s;
}

void apply_scale(RegistrarConfig& config, float radius) {
  apply_radius(config, radius);
  if (radius >= kStreetRadius) {
    config.verify.top_k = kStreetVerifyTopK;
    config.estimator = EstimatorKind::Ransac;
  }
}

ScalePreset parse_scale_preset(const std::string& name) {
  if (name == "object") return ScalePreset::Object;
  if (name == "indoor") return ScalePreset::Indoor;
  if (name == "outdoor") return ScalePreset::Outdoor;
  throw InputError("unknown preset '" + name + "' (expected object, indoor or outdoor)");
}

std::string to_string(ScalePreset preset) {
  switch (preset) {
    case ScalePreset::Object: return "object";
    case ScalePreset::Indoor: return "indoor";
    case ScalePreset::Outdoor: return "outdoor";
  }
  return "indoor";
}

float preset_radius(ScalePreset preset) {
  switch (preset) {
    case ScalePreset::Object: return 0.05f;
    case ScalePreset::Indoor: return kReferenceRadius;
    case ScalePreset::Outdoor: return 2.0f;
  }
  return kReferenceRadius;
}

double robust_extent(const Points& cloud) { return robust_extent_of(cloud); }
double robust_extent(const PointsD& cloud) { return robust_extent_of(cloud); }

ScaleChoice choose_radius(const Points& source, const Points& target, float model_radius) {
  return choose_radius_from_extents(robust_extent(source), robust_extent(target), model_radius);
}

ScaleChoice choose_radius(const PointsD& source, const PointsD& target, float model_radius) {
  return choose_radius_from_extents(robust_extent(source), robust_extent(target), model_radius);
}

int nearest_model_radius(float radius, const std::vector<float>& model_radii) {
  int best = -1;
  double best_gap = 0.0;
  for (std::size_t i = 0; i < model_radii.size(); ++i) {
    const double gap = std::abs(std::log(static_cast<double>(radius) / model_radii[i]));
    if (best < 0 || gap < best_gap) {
      best = static_cast<int>(i);
      best_gap = gap;
    }
  }
  return best;
}

ScaleChoice preset_scale(ScalePreset preset, const PointsD& source, const PointsD& target) {
  ScaleChoice c;
  c.radius = preset_radius(preset);
  c.reason = "--preset " + to_string(preset);
  if (preset != ScalePreset::Object) return c;
  // The estimate before any snapping: a model radius no estimate can be within 2x of.
  const ScaleChoice a = choose_radius(source, target, 1e30f);
  if (!(a.extent > 0.0)) return c;
  c.extent = a.extent;
  c.estimate = a.estimate;
  c.radius = std::clamp(a.estimate, kObjectRadiusMin, kObjectRadiusMax);
  c.reason += ": the smaller cloud spans " + format_metres(a.extent) + " -> R " + format_metres(c.radius) +
              " (auto estimate kept within " + format_metres(kObjectRadiusMin) + "-" + format_metres(kObjectRadiusMax) +
              ")";
  return c;
}

ScaleChoice choose_radius_from_extents(double es, double et, float model_radius) {
  if (!(model_radius > 0.f)) throw InputError("choose_radius: the model radius must be positive");
  ScaleChoice c;
  c.extent = std::min(es, et);
  if (!(c.extent > 0.0)) {
    c.radius = model_radius;
    c.estimate = model_radius;
    c.snapped = true;
    c.reason = "the clouds have no extent: the model's R = " + format_metres(model_radius);
    return c;
  }
  c.estimate = static_cast<float>(kAutoGain * std::pow(c.extent, kAutoPower));
  const double factor = c.estimate > model_radius ? c.estimate / model_radius : model_radius / c.estimate;
  c.snapped = factor <= kSnapFactor;
  c.radius = c.snapped ? model_radius : c.estimate;
  c.reason = std::string(es <= et ? "source" : "target") + " (the smaller cloud) spans " + format_metres(c.extent) +
             " -> R estimate " + format_metres(c.estimate) +
             (c.snapped ? ", within 2x of the model's " + format_metres(model_radius) + ": using the model's"
                        : ", more than 2x from the model's " + format_metres(model_radius) + ": using the estimate");
  return c;
}

}  // namespace spherenet
