// SPDX-License-Identifier: BSD-3-Clause
// Depth camera model. Noise is applied in disparity space d = f b / z, the quantity a structured-light sensor
// measures: a Gaussian disparity error of sigma_d gives sigma_z = z^2 sigma_d / (f b), i.e. the quadratic growth
// reported for Kinect v1 (Khoshelham & Elberink 2012), and quantising d to 1/8 px gives the familiar depth steps.
#include <spherenet/synth/raycast.hpp>
#include <spherenet/synth/sensor.hpp>

#include <spherenet/util/random.hpp>

#include <cmath>

namespace spherenet::synth {

void CameraIntrinsics::validate() const {
  if (width < 8 || height < 8 || width > 8192 || height > 8192)
    throw InputError("camera size must be between 8 and 8192 pixels, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy))
    throw InputError("camera focal lengths must be positive");
  if (!std::isfinite(cx) || !std::isfinite(cy)) throw InputError("camera principal point must be finite");
}

void DepthSensorConfig::validate() const {
  if (!(min_depth > 0) || !(max_depth > min_depth))
    throw InputError("sensor range needs 0 < min_depth < max_depth (got " + std::to_string(min_depth) + ", " +
                     std::to_string(max_depth) + ")");
  if (!(sigma_z_1m >= 0) || sigma_z_1m > 0.1) throw InputError("sigma_z_1m must be in [0, 0.1] m");
  if (!(baseline > 0)) throw InputError("sensor baseline must be positive");
  if (!(disparity_subpixel >= 0)) throw InputError("disparity_subpixel must be >= 0 (0 = no quantisation)");
  if (!(max_incidence_deg > 0 && max_incidence_deg <= 90)) throw InputError("max_incidence_deg must be in (0, 90]");
  if (!(dropout_ramp_deg >= 0 && dropout_ramp_deg <= max_incidence_deg))
    throw InputError("dropout_ramp_deg must be in [0, max_incidence_deg]");
  if (!(edge_jump > 0)) throw InputError("edge_jump must be positive");
  for (double p : {edge_dropout, random_dropout})
    if (!(p >= 0 && p <= 1)) throw InputError("dropout probabilities must be in [0, 1]");
}

double depth_sigma(const DepthSensorConfig& sensor, double z) { return sensor.sigma_z_1m * z * z; }

namespace {

// The true depth (0: no hit) and the cosine of the incidence angle of every pixel's ray.
void cast_rays(const Geometry& scene, const Eigen::Isometry3d& T_world_camera, const CameraIntrinsics& K,
               const DepthSensorConfig& sensor, std::vector<float>& truth, std::vector<float>& cos_inc) {
  const int W = K.width, H = K.height;
  const Eigen::Matrix3f R = T_world_camera.rotation().cast<float>();
  const Eigen::Vector3f origin = T_world_camera.translation().cast<float>();
  // Ray casting: d = R (x, y, 1) so the hit parameter is the depth z itself.
#pragma omp parallel for schedule(dynamic, 4)
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const Eigen::Vector3f dc(static_cast<float>((u - K.cx) / K.fx), static_cast<float>((v - K.cy) / K.fy), 1.f);
      Ray ray{origin, R * dc, static_cast<float>(0.5 * sensor.min_depth), static_cast<float>(1.5 * sensor.max_depth)};
      const Hit hit = scene.intersect(ray);
      if (!hit.valid()) continue;
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      truth[i] = hit.t;
      cos_inc[i] = std::fabs(hit.normal.dot(ray.direction)) / ray.direction.norm();
    }
  }
}

// Depth edges (occlusion boundaries): a 4-neighbour without a return or more than edge_jump * z away.
bool at_depth_edge(const std::vector<float>& truth, int W, int H, int u, int v, double z, double edge_jump) {
  const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
  for (int k = 0; k < 4; ++k) {
    const int uu = u + du[k], vv = v + dv[k];
    if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
    const double zn = truth[static_cast<std::size_t>(vv) * W + uu];
    if (zn <= 0.0 || std::fabs(zn - z) > edge_jump * z) return true;
  }
  return false;
}

}  // namespace

DepthImage render_depth(const Geometry& scene, const Eigen::Isometry3d& T_world_camera, const CameraIntrinsics& K,
                        const DepthSensorConfig& sensor, std::uint64_t seed) {
  K.validate();
  sensor.validate();
  const int W = K.width, H = K.height;
  DepthImage img;
  img.width = W;
  img.height = H;
  std::vector<float> truth(static_cast<std::size_t>(W) * H, 0.f);
  std::vector<float> cos_inc(truth.size(), 0.f);
  cast_rays(scene, T_world_camera, K, sensor, truth, cos_inc);
  const double fb = K.fx * sensor.baseline;
  const double sigma_d = sensor.sigma_z_1m * fb;  // disparity sigma giving sigma_z_1m at 1 m
  const double cos_max = std::cos(sensor.max_incidence_deg * M_PI / 180.0);
  const double cos_ramp = std::cos(sensor.dropout_ramp_deg * M_PI / 180.0);
  img.depth.assign(truth.size(), 0.f);
#pragma omp parallel for schedule(static)
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      const double z = truth[i];
      if (z <= 0.0) continue;
      const std::uint64_t item = 4 * i;  // 4 random streams per pixel
      // grazing incidence: certain dropout beyond max, linear ramp before it
      const double c = cos_inc[i];
      if (c < cos_max) continue;
      if (c < cos_ramp && cos_ramp > cos_max) {
        const double p = (cos_ramp - c) / (cos_ramp - cos_max);
        if (hash_uniform(seed, item) < p) continue;
      }
      // the pattern is lost on both sides of a depth jump
      const bool edge = at_depth_edge(truth, W, H, u, v, z, sensor.edge_jump);
      if (edge && hash_uniform(seed, item + 1) < sensor.edge_dropout) continue;
      if (hash_uniform(seed, item + 2) < sensor.random_dropout) continue;
      double zm = z;
      if (sensor.noise) {
        double d = fb / z + sigma_d * hash_normal(seed, item + 3);
        if (sensor.disparity_subpixel > 0) d = std::round(d * sensor.disparity_subpixel) / sensor.disparity_subpixel;
        if (d <= 0.0) continue;
        zm = fb / d;
      }
      if (zm < sensor.min_depth || zm > sensor.max_depth) continue;
      img.depth[i] = static_cast<float>(zm);
    }
  }
  return img;
}

Points depth_to_points(const DepthImage& image, const CameraIntrinsics& K, int stride) {
  Points pts;
  stride = std::max(1, stride);
  for (int v = 0; v < image.height; v += stride)
    for (int u = 0; u < image.width; u += stride) {
      const float z = image.at(u, v);
      if (z <= 0.f) continue;
      pts.emplace_back(static_cast<float>((u - K.cx) / K.fx) * z, static_cast<float>((v - K.cy) / K.fy) * z, z);
    }
  return pts;
}

}  // namespace spherenet::synth
