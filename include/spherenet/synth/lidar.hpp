// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A spinning multi-beam LiDAR (Velodyne HDL-64E-like): one ray per (azimuth step, beam) from the sensor origin,
// hit range with Gaussian range noise, reflectance-based intensity and return dropouts for weak signals
// (low reflectance, grazing incidence, long range). Points are returned in the sensor frame (x forward,
// y left, z up) in firing order (azimuth outer, beam inner). Per-ray random numbers come from a stateless
// hash of (seed, ray), so scans do not depend on the thread count.
#include <spherenet/synth/raycast.hpp>
#include <spherenet/types.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace spherenet::synth {

/// HDL-64E-like elevations (deg, top to bottom): 32 upper beams +2.0 .. -8.33, 32 lower beams -8.83 .. -24.8.
std::vector<double> hdl64e_elevations();

struct LidarConfig {
  std::vector<double> elevations_deg = hdl64e_elevations();  ///< one entry per beam
  int azimuth_steps = 2048;         ///< firings per revolution (HDL-64E at 10 Hz: ~2000, 0.18 deg)
  double min_range = 2.0;           ///< m, closer returns are discarded (the vehicle itself)
  double max_range = 80.0;          ///< m
  double range_sigma = 0.02;        ///< m, Gaussian range noise (HDL-64E spec: < 2 cm)
  double max_incidence_deg = 88.0;  ///< no return beyond this angle between ray and surface normal
  // Return probability p = clamp((s - s_min) / (s_full - s_min), 0, 1) * (1 - random_dropout) for the signal
  // s = reflectance * cos(incidence) * min(1, (reference_range / range)^2).
  double reference_range = 30.0;  ///< m
  double signal_min = 0.001;      ///< below: never a return
  double signal_full = 0.01;      ///< above: always a return (up to random dropout)
  double random_dropout = 0.01;   ///< extra random loss per ray
  double intensity_sigma = 0.02;  ///< noise on the reported reflectance value in [0, 1]
  bool noise = true;              ///< false: exact ranges and intensities (dropouts still apply)
  void validate() const;          ///< throws InputError
};

struct LidarScan {
  Points points;                  ///< sensor frame
  std::vector<float> intensity;   ///< [0, 1], one per point
  std::vector<float> true_range;  ///< noise-free range of each point (for tests and statistics)
};

/// One revolution from pose T_world_sensor (no motion during the sweep). `reflectance[shape]` of the hit shape
/// (missing entries: 0.3).
LidarScan scan_lidar(const Geometry& geometry, const std::vector<float>& reflectance,
                     const Eigen::Isometry3d& T_world_sensor, const LidarConfig& config, std::uint64_t seed);

}  // namespace spherenet::synth
