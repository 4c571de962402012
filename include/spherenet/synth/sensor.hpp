// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Virtual structured-light depth camera (Kinect v1 / PrimeSense-like): pinhole ray casting, then a sensor
// model applied per pixel: range limits, dropouts at grazing incidence and at depth edges, random dropouts,
// Gaussian noise in disparity (so sigma_z grows with z^2) and sub-pixel disparity quantisation.
#include <spherenet/types.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace spherenet::synth {

class Geometry;

/// Pinhole intrinsics in pixels; x right, y down, z forward (OpenCV / 3DMatch camera convention).
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 585.0;  ///< PrimeSense depth camera focal length (7-Scenes / 3DMatch use 585)
  double fy = 585.0;
  double cx = 320.0;
  double cy = 240.0;
  void validate() const;  ///< throws InputError
};

struct DepthSensorConfig {
  double min_depth = 0.4;         ///< m; nearer returns are missing (PrimeSense minimum range)
  double max_depth = 4.0;         ///< m; farther returns are missing
  double sigma_z_1m = 0.0015;     ///< m; Gaussian depth noise at 1 m before quantisation, scales with z^2
  double baseline = 0.075;        ///< m; projector-camera baseline (sets the disparity scale f * b)
  double disparity_subpixel = 8;  ///< disparity is quantised to 1/subpixel px (Kinect v1: 1/8); 0 = off
  double max_incidence_deg = 78;  ///< beyond this angle between ray and surface normal no depth
  double dropout_ramp_deg = 60;   ///< from here to max_incidence the dropout probability rises linearly to 1
  double edge_jump = 0.05;        ///< relative depth jump (|dz| / z) to a 4-neighbour that marks a depth edge
  double edge_dropout = 0.8;      ///< probability that a depth-edge pixel is missing
  double random_dropout = 0.005;  ///< probability that any pixel is missing
  bool noise = true;              ///< false: exact depths (tests, ablations); dropouts still apply
  void validate() const;          ///< throws InputError
};

/// Depth image, row-major, 0 = missing.
struct DepthImage {
  int width = 0, height = 0;
  std::vector<float> depth;
  float at(int u, int v) const { return depth[static_cast<std::size_t>(v) * width + u]; }
};

/// Renders the depth seen from `T_world_camera` (camera -> world). `seed` drives the per-pixel noise through
/// a stateless hash, so the image does not depend on the number of threads. OpenMP over rows.
DepthImage render_depth(const Geometry& scene, const Eigen::Isometry3d& T_world_camera, const CameraIntrinsics& K,
                        const DepthSensorConfig& sensor, std::uint64_t seed);

/// Back-projects valid pixels into the camera frame (every `stride`-th pixel in u and v).
Points depth_to_points(const DepthImage& image, const CameraIntrinsics& K, int stride = 1);

/// The standard deviation of the measured depth at depth z implied by `sensor` (Gaussian part only).
double depth_sigma(const DepthSensorConfig& sensor, double z);

}  // namespace spherenet::synth
