// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The policy that turns a user's few choices into a full RegistrarConfig for a pair of clouds, in one order:
//   1. built-in defaults (RegistrarConfig{}, set for R = 0.30 m)
//   2. the scale: R from --radius, a preset, or the data (auto), and every distance that follows R
//      (apply_scale; the street-scale estimator and verification)
//   3. the settings the user gave explicitly (a flag or a config key) keep their values
// The apps only map options onto RegistrationOptions; the library decides.
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/scale.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace spherenet {

/// The settings apply_scale() changes, marked where the user gave them explicitly (those keep their values).
struct ExplicitSettings {
  bool inlier_threshold = false;
  bool fpfh_voxel = false;
  bool keypoint_voxel = false;
  bool icp_voxel = false;
  bool icp_distance = false;
  bool trust_distance = false;
  bool estimator = false;
  bool verify_top_k = false;
};

/// `user` with apply_scale(radius) applied to every setting not marked explicit in `given`.
RegistrarConfig scaled_config(const RegistrarConfig& user, float radius, const ExplicitSettings& given);

/// How the scale was asked for: a radius (> 0), else a preset ("object", "indoor", "outdoor"), else auto.
struct ScaleRequest {
  float radius = 0.f;
  std::string preset;
};
/// InputError for a preset name that is not one, or a radius together with a preset.
void check_scale_request(const ScaleRequest& request);

/// The run's scale: the radius, else the preset's, else choose_radius from the clouds against `model_radius`.
ScaleChoice resolve_scale(const ScaleRequest& request, const PointsD& source, const PointsD& target,
                          float model_radius);

/// The bundled model trained nearest the run's scale (the indoor default or the outdoor model); "" when at most
/// one model is installed (loading then takes the default or says none is there).
std::string choose_bundled_model(const ScaleRequest& request, const PointsD& source, const PointsD& target);

/// The user tier of the API: the few choices a user makes, with good defaults; every other setting lives
/// in `advanced` (the stage-level config, for studies and experts). prepare_run() resolves them for a pair.
struct RegistrationOptions {
  DescriptorKind descriptor = DescriptorKind::Scnn;
  std::string preset;        ///< "object", "indoor", "outdoor"; empty: auto (or `radius`)
  float radius = 0.f;        ///< > 0: this support radius R (m); 0: auto or the preset
  std::string model_path;    ///< SCNN model; empty: the bundled model trained nearest the run's scale
  int num_keypoints = 5000;  ///< keypoints per cloud: the most a pair gets
  /// Effort that adapts: fewer keypoints first (advanced.keypoint_rounds, 500, 1000, 2500), more only while
  /// the result is not trusted; false: num_keypoints for every pair.
  bool adaptive_keypoints = true;
  /// empty: the scale's default (MAC; RANSAC at street scale)
  std::optional<EstimatorKind> estimator;
  float inlier_threshold = 0.f;  ///< > 0: the estimators' inlier threshold (m); 0: R / 6
  bool refine_icp = false;       ///< point-to-plane ICP on the full clouds after the estimate
  std::uint64_t seed = 42;       ///< every random choice derives from it
  int num_threads = 0;           ///< <= 0: OMP_NUM_THREADS or all cores
  /// Expert settings. Those that follow the scale are set from R unless marked in `given`.
  RegistrarConfig advanced;
  ExplicitSettings given;
};

/// Everything a registration of this pair needs, resolved once.
struct RunSetup {
  RegistrarConfig config;                  ///< the final settings (Registrar(config, model))
  ScaleChoice scale;                       ///< R and why
  std::shared_ptr<const ScnnModel> model;  ///< SCNN: the loaded model; FPFH: nullptr
};

/// Model choice and load (SCNN), scale, and the scaled config, in the order of the file comment.
RunSetup prepare_run(const RegistrationOptions& options, const PointsD& source, const PointsD& target);

/// Loads the SCNN model a config names (Registrar::load_model's contract).
using ModelLoader = std::function<std::shared_ptr<const ScnnModel>(const RegistrarConfig&)>;
/// prepare_run with the model from `load_model` (e.g. a cache, so that many pairs share one loaded model).
RunSetup prepare_run(const RegistrationOptions& options, const PointsD& source, const PointsD& target,
                     const ModelLoader& load_model);

/// One call: prepare_run, then Registrar::align on the clouds (in double, as read_cloud returns them).
RegistrationResult register_clouds(const PointsD& source, const PointsD& target,
                                   const RegistrationOptions& options = {});

}  // namespace spherenet
