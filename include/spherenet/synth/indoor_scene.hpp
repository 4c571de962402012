// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Procedural indoor scenes in metres (z up, floor at z = 0): one or more connected rectangular rooms with walls,
// floor, ceiling, doors / wide openings / windows, wall details, furniture assembled from primitives, clutter on
// every support surface, and real meshes from ../shared/data placed at object scale. Seeded and reproducible.
#include <spherenet/synth/raycast.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace spherenet::synth {

struct IndoorSceneConfig {
  int min_rooms = 1;  ///< rooms per scene, drawn uniformly in [min_rooms, max_rooms]
  int max_rooms = 3;
  double min_room_side = 3.0;  ///< m, interior side lengths drawn in [min, max]
  double max_room_side = 6.5;
  double min_height = 2.4;  ///< m, ceiling height (one per scene)
  double max_height = 3.0;
  double wall_thickness = 0.12;            ///< m
  double wide_opening_probability = 0.35;  ///< a connection is an open-plan gap instead of a door
  double window_probability = 0.5;         ///< per exterior wall
  double furniture_coverage = 0.22;        ///< target fraction of floor area covered by furniture footprints
  double clutter_density = 9.0;            ///< clutter items per m^2 of free support surface (tables, shelves, tops)
  double mesh_probability = 0.3;           ///< chance that a clutter item is a real mesh (when meshes are loaded)
  double mesh_min_size = 0.12;             ///< m, largest side of a mesh placed as clutter
  double mesh_max_size = 0.45;
  double max_bevel = 0.02;  ///< m, edge chamfer of furniture boxes drawn in [0, max_bevel]
  void validate() const;    ///< throws InputError
};

/// Real meshes available as objects (prepared for ray casting once, shared by all scenes).
struct MeshLibrary {
  std::vector<std::shared_ptr<const MeshShape>> meshes;
  std::vector<std::string> names;
  std::size_t total_triangles = 0;
};
/// Loads and normalises the meshes (unit largest side); throws InputError on an unreadable file.
MeshLibrary load_mesh_library(const std::vector<std::string>& paths);

/// 2D axis-aligned rectangle on the floor (x0 < x1, y0 < y1).
struct Rect2 {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double area() const { return (x1 - x0) * (y1 - y0); }
  bool contains(double x, double y, double margin = 0) const {
    return x >= x0 + margin && x <= x1 - margin && y >= y0 + margin && y <= y1 - margin;
  }
  bool overlaps(const Rect2& o, double margin = 0) const {
    return x0 < o.x1 + margin && o.x0 < x1 + margin && y0 < o.y1 + margin && o.y0 < y1 + margin;
  }
};

/// What a trajectory planner needs to know: where the free floor is and how rooms connect.
struct FloorPlan {
  std::vector<Rect2> rooms;  ///< interior of each room
  struct Door {
    int room_a = -1, room_b = -1;
    Eigen::Vector2d center;  ///< on the shared wall line
    Eigen::Vector2d normal;  ///< unit, across the wall from room_a into room_b
  };
  std::vector<Door> doors;
  std::vector<Rect2> obstacles;  ///< footprints of furniture (axis-aligned bounds)
  double ceiling = 2.5;
  /// True if (x, y) is inside some room at least `wall_margin` from its walls and outside every obstacle
  /// inflated by `obstacle_margin`.
  bool free(double x, double y, double wall_margin, double obstacle_margin) const;
};

struct IndoorScene {
  Geometry geometry;  ///< built, ready for ray casting
  FloorPlan plan;
  std::map<std::string, int> counts;  ///< number of objects per category (furniture, clutter, meshes, ...)
};

/// Generates a scene; identical output for identical (config, meshes, seed).
IndoorScene generate_indoor_scene(const IndoorSceneConfig& config, const MeshLibrary& meshes, std::uint64_t seed);

}  // namespace spherenet::synth
