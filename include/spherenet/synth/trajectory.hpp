// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A smooth hand-held-like camera path through a FloorPlan: waypoints in free floor space (visiting rooms through
// their doors), a Catmull-Rom spline traversed at constant walking speed, a look-at target moving along its own
// spline, and small hand shake / roll on top. Poses are T_world_camera with the camera looking along +z, y down.
#include <spherenet/synth/indoor_scene.hpp>

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace spherenet::synth {

struct TrajectoryConfig {
  double fps = 30.0;        ///< frames per second (PrimeSense: 30)
  double speed = 0.3;       ///< m/s along the path
  double min_height = 1.1;  ///< m, camera height range at waypoints
  double max_height = 1.7;
  double wall_margin = 0.5;        ///< m, waypoints keep this far from walls
  double obstacle_margin = 0.25;   ///< m, and this far from furniture footprints
  double min_look_distance = 1.2;  ///< m, look-at targets at least this far from the camera waypoint
  double max_look_distance = 3.2;
  double room_change_probability = 0.35;  ///< after each waypoint: walk to a neighbouring room
  double shake_translation = 0.004;       ///< m, amplitude of hand shake (a few sinusoids per axis)
  double shake_rotation_deg = 0.6;        ///< deg
  double max_roll_deg = 6.0;              ///< deg, slow roll
  void validate() const;                  ///< throws InputError
};

/// `num_frames` camera poses (camera -> world). Throws InputError when the plan has no free floor space.
std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> generate_trajectory(
    const FloorPlan& plan, const TrajectoryConfig& config, int num_frames, std::uint64_t seed);

}  // namespace spherenet::synth
