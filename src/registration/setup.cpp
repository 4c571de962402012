// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/setup.hpp>

#include <spherenet/features/scnn_model.hpp>

#include <vector>

namespace spherenet {

RegistrarConfig scaled_config(const RegistrarConfig& user, float radius, const ExplicitSettings& given) {
  RegistrarConfig c = user;
  apply_scale(c, radius);
  if (given.inlier_threshold) c.ransac.inlier_threshold = user.ransac.inlier_threshold;
  if (given.fpfh_voxel) c.fpfh.voxel_size = user.fpfh.voxel_size;
  if (given.keypoint_voxel) c.keypoint_voxel_size = user.keypoint_voxel_size;
  if (given.icp_voxel) c.icp.voxel_size = user.icp.voxel_size;
  if (given.icp_distance) c.icp.max_correspondence_distance = user.icp.max_correspondence_distance;
  if (given.trust_distance) c.trust.inlier_distance = user.trust.inlier_distance;
  if (given.estimator) c.estimator = user.estimator;
  if (given.verify_top_k) c.verify.top_k = user.verify.top_k;
  return c;
}

void check_scale_request(const ScaleRequest& request) {
  if (!request.preset.empty()) parse_scale_preset(request.preset);
  if (request.radius > 0.f && !request.preset.empty()) throw InputError("a radius and a preset exclude each other");
  if (!(request.radius >= 0.f)) throw InputError("the support radius must be a positive number (m)");
}

ScaleChoice resolve_scale(const ScaleRequest& request, const PointsD& source, const PointsD& target,
                          float model_radius) {
  ScaleChoice c;
  if (request.radius > 0.f) {
    c.radius = request.radius;
    c.reason = "--radius";
  } else if (!request.preset.empty()) {
    c = preset_scale(parse_scale_preset(request.preset), source, target);
  } else {
    c = choose_radius(source, target, model_radius);
    c.reason = "auto: " + c.reason;
  }
  return c;
}

std::string choose_bundled_model(const ScaleRequest& request, const PointsD& source, const PointsD& target) {
  const std::vector<std::string> paths = bundled_model_paths();
  if (paths.size() < 2) return "";
  std::vector<float> radii;
  radii.reserve(paths.size());
  for (const auto& path : paths) radii.push_back(read_model_info(path).spheroid.radius);
  float wanted = request.radius;
  if (!(wanted > 0.f) && !request.preset.empty())
    wanted = preset_scale(parse_scale_preset(request.preset), source, target).radius;
  if (!(wanted > 0.f)) {  // auto: the data's estimate before snapping
    const ScaleChoice c = choose_radius(source, target, radii.front());
    wanted = c.extent > 0.0 ? c.estimate : radii.front();
  }
  return paths[static_cast<std::size_t>(nearest_model_radius(wanted, radii))];
}

namespace {

// The user tier's choices over the expert settings; those the user set count as given.
RegistrarConfig user_config(const RegistrationOptions& o, ExplicitSettings& given) {
  RegistrarConfig c = o.advanced;
  c.descriptor = o.descriptor;
  c.model_path = o.model_path;
  c.num_keypoints = o.num_keypoints;
  if (!o.adaptive_keypoints) c.keypoint_rounds.clear();
  c.refine_icp = o.refine_icp;
  c.seed = o.seed;
  c.num_threads = o.num_threads;
  if (o.estimator) {
    c.estimator = *o.estimator;
    given.estimator = true;
  }
  if (o.inlier_threshold > 0.f) {
    c.ransac.inlier_threshold = o.inlier_threshold;
    given.inlier_threshold = true;
  }
  return c;
}

}  // namespace

RunSetup prepare_run(const RegistrationOptions& options, const PointsD& source, const PointsD& target) {
  return prepare_run(options, source, target, &Registrar::load_model);
}

RunSetup prepare_run(const RegistrationOptions& options, const PointsD& source, const PointsD& target,
                     const ModelLoader& load_model) {
  const ScaleRequest request{options.radius, options.preset};
  check_scale_request(request);
  ExplicitSettings given = options.given;
  RegistrarConfig user = user_config(options, given);
  RunSetup setup;
  if (user.descriptor == DescriptorKind::Scnn) {
    if (user.model_path.empty()) user.model_path = choose_bundled_model(request, source, target);
    setup.model = load_model(user);
  }
  const float model_radius = setup.model ? setup.model->info().spheroid.radius : kReferenceRadius;
  setup.scale = resolve_scale(request, source, target, model_radius);
  setup.config = scaled_config(user, setup.scale.radius, given);
  return setup;
}

RegistrationResult register_clouds(const PointsD& source, const PointsD& target, const RegistrationOptions& options) {
  const RunSetup setup = prepare_run(options, source, target);
  return Registrar(setup.config, setup.model).align(source, target);
}

}  // namespace spherenet
