// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The vehicle path through an OutdoorScene: the route's street centre lines offset to the right-hand lane,
// corners rounded with circular arcs, sampled at the scan rate at a slowly varying speed. The sensor sits at a
// fixed height above the road and pitches / rolls with the terrain. Poses are T_world_velodyne
// (velodyne frame: x forward, y left, z up).
#include <spherenet/synth/outdoor_scene.hpp>
#include <spherenet/synth/overlap.hpp>

#include <cstdint>

namespace spherenet::synth {

struct OutdoorDriveConfig {
  double speed = 8.0;             ///< m/s mean driving speed (KITTI odometry averages ~8-10 m/s)
  double speed_variation = 0.25;  ///< relative amplitude of the slow speed change (two sinusoids)
  double scan_rate = 10.0;        ///< Hz, one scan per revolution (HDL-64E at 10 Hz)
  double lane_offset = 1.75;      ///< m right of the street centre line
  double sensor_height = 1.73;    ///< m above the road (KITTI's velodyne mount)
  double turn_radius = 9.0;       ///< m, corner arcs at intersections
  void validate() const;          ///< throws InputError
};

/// Route length needed for `num_scans` scans (with margins for the corners).
double required_route_length(const OutdoorDriveConfig& config, int num_scans);

/// `num_scans` poses T_world_velodyne along the scene's route. Throws InputError if the route is too short.
Poses generate_drive(const OutdoorScene& scene, const OutdoorDriveConfig& config, int num_scans, std::uint64_t seed);

}  // namespace spherenet::synth
