// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Procedural outdoor street scenes in metres (world frame W: z up): a Manhattan grid of streets on gently
// sloped terrain, a route through it, and along the streets the route uses: raised sidewalks with curbs,
// building facades (ledges, pilasters, balconies), fences, parked cars, trees, street lamps and sign poles.
// Every shape has a reflectance for the LiDAR model. Seeded and reproducible.
#include <spherenet/synth/raycast.hpp>

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace spherenet::synth {

struct OutdoorSceneConfig {
  double min_block = 70.0;  ///< m, grid pitch (street centre to street centre) drawn in [min, max]
  double max_block = 110.0;
  double road_width = 12.0;           ///< m, curb to curb (two lanes + two parking strips)
  double sidewalk_width = 3.0;        ///< m
  double curb_height = 0.12;          ///< m, sidewalks and blocks are raised by this much
  double slope = 0.03;                ///< max terrain slope (rise / run) of the gentle terrain undulation
  double turn_probability = 0.35;     ///< at each intersection the route turns left or right
  double building_probability = 0.8;  ///< per block side stretch: building row, else fence / open lot
  double min_building_height = 5.0;   ///< m
  double max_building_height = 24.0;
  double car_density = 0.55;       ///< fraction of the curb length (both sides) taken by parked cars
  double tree_spacing = 12.0;      ///< m, mean distance between sidewalk trees (where a side has trees)
  double pole_spacing = 30.0;      ///< m, street lamps on each side
  double ground_resolution = 2.0;  ///< m, terrain mesh cell size (curb lines are added exactly)
  void validate() const;           ///< throws InputError
};

/// A drivable route: polyline of intersection centres in W (xy), in driving order.
struct StreetRoute {
  std::vector<Eigen::Vector2d, Eigen::aligned_allocator<Eigen::Vector2d>> nodes;
  double length() const;
};

struct OutdoorScene {
  Geometry geometry;               ///< built, ready for ray casting
  std::vector<float> reflectance;  ///< per shape in geometry, [0, 1]
  StreetRoute route;
  double pitch = 90.0;  ///< grid pitch actually drawn
  double road_width = 12.0;
  // terrain z = a1 sin(k1 . xy + p1) + a2 sin(k2 . xy + p2) (+ curb height off the road)
  Eigen::Vector2d k1 = Eigen::Vector2d::Zero(), k2 = Eigen::Vector2d::Zero();
  double a1 = 0, a2 = 0, p1 = 0, p2 = 0;
  std::map<std::string, int> counts;  ///< objects per category
  /// Road-surface height (without curbs) at (x, y).
  double terrain(double x, double y) const;
  /// Its gradient (dz/dx, dz/dy).
  Eigen::Vector2d terrain_gradient(double x, double y) const;
};

/// Generates a scene whose route is at least `route_length` metres long; identical output for identical
/// (config, route_length, seed).
OutdoorScene generate_outdoor_scene(const OutdoorSceneConfig& config, double route_length, std::uint64_t seed);

}  // namespace spherenet::synth
