#pragma once
// SPDX-License-Identifier: BSD-3-Clause
// The indoor scene's building kit (private to src/synth): primitives placed in furniture-local frames,
// furniture assembled from them, and clutter on the support surfaces the furniture leaves behind.
// Everything is assembled from a few primitives (bevelled boxes, frusta, ellipsoids, meshes); variety of local
// shape matters more than looks, since the descriptor learns from local geometry.
#include <spherenet/synth/indoor_scene.hpp>
#include <spherenet/util/random.hpp>

#include <Eigen/Geometry>
#include <map>
#include <string>
#include <vector>

namespace spherenet::synth::indoor {

using V3 = Eigen::Vector3f;

inline Eigen::Matrix3f rot_z(double a) {
  return Eigen::AngleAxisf(static_cast<float>(a), V3::UnitZ()).toRotationMatrix();
}
inline Eigen::Matrix3f rot_x(double a) {
  return Eigen::AngleAxisf(static_cast<float>(a), V3::UnitX()).toRotationMatrix();
}
inline Eigen::Matrix3f rot_y(double a) {
  return Eigen::AngleAxisf(static_cast<float>(a), V3::UnitY()).toRotationMatrix();
}

/// A furniture-local frame: origin on the floor (or a surface), x = width, y = depth (front = +y), z up.
struct Frame {
  V3 origin = V3::Zero();
  double yaw = 0;
  Eigen::Matrix3f R() const { return rot_z(yaw); }
  V3 to_world(const V3& p) const { return R() * p + origin; }
  Frame child(const V3& p, double dyaw) const { return Frame{to_world(p), yaw + dyaw}; }
};

/// A horizontal rectangle objects can stand on.
struct Surface {
  Frame f;  ///< origin at the centre of the surface top
  double hx = 0, hy = 0;
  double clearance = 0.4;  ///< free height above it
  bool shelf = false;      ///< bookshelf board: rows of books instead of scattered items
};

/// What stands on one furniture footprint.
enum class Furniture { table, round_table, shelf, cabinet, sofa, bed, boxes, round_thing, pedestal_mesh, desk, chair };

/// The kinds of round things (one footprint, drawn in Builder::round_thing).
enum class RoundThing { bin, plant, floor_lamp, column };

/// The kinds of small items scattered on a support surface.
enum class ClutterItem { box, cup, bottle, ball, bowl, book_stack };

/// Adds shapes to a scene's Geometry, counting objects per category (the manifest's object counts) and
/// collecting the support surfaces that the clutter is placed on at the end.
class Builder {
 public:
  Builder(Geometry& g, Rng& rng, const IndoorSceneConfig& cfg, const MeshLibrary& lib,
          std::map<std::string, int>& counts)
      : g_(g), rng_(rng), cfg_(cfg), lib_(lib), counts_(counts) {}

  void count(const std::string& what) { ++counts_[what]; }
  /// A random edge chamfer for furniture boxes: 30 % sharp, else up to the configured maximum.
  double bevel();

  // ---- primitives in a frame (c: centre in the frame, half extents / radii in metres)
  void box(const Frame& f, const V3& c, const V3& half, double bevel = 0, double dyaw = 0);
  /// Frustum along local z (axis 2), or lying along x (axis 0) / y (axis 1).
  void frustum(const Frame& f, const V3& c, double r0, double r1, double half_h, int axis = 2);
  void ellipsoid(const Frame& f, const V3& c, const V3& radii, double dyaw = 0);
  /// A random real mesh standing on the frame's z = 0 plane at `c`, largest side = size (false if no meshes
  /// are loaded). Orientation: one of the six axis-aligned "up" choices, then a random yaw, so the bottom is
  /// exactly at the surface. Returns its footprint radius and height.
  bool mesh(const Frame& f, const V3& c, double size, double& radius, double& height);

  // ---- furniture on a footprint W x D (front +y); adds its support surfaces
  void furniture(Furniture kind, const Frame& f, double W, double D, double ceiling);
  /// Returns the height of the table top.
  double table(const Frame& f, double W, double D);
  void round_table(const Frame& f, double W);
  void chair(const Frame& f);
  void shelf(const Frame& f, double W, double D, double ceiling);
  void cabinet(const Frame& f, double W, double D, double H);
  void sofa(const Frame& f, double W, double D);
  void bed(const Frame& f, double W, double D);
  void boxes(const Frame& f, double W, double D);
  void round_thing(const Frame& f, double W, double ceiling);
  void pedestal_mesh(const Frame& f, double W);
  /// A table with a monitor, a keyboard on the top and a tower under it.
  void desk(const Frame& f, double W, double D);

  // ---- clutter
  /// Scattered items (or rows of books on a shelf board), about `density` per m^2 of the surface.
  void clutter(const Surface& s, double density);

  std::vector<Surface> surfaces;

 private:
  void cabinet_fronts(const Frame& f, double W, double D, double H, double z0);
  void books(const Surface& s);
  /// One primitive item of footprint radius r at c; returns the radius it actually takes.
  double clutter_item(const Surface& s, const V3& c, double r, double hmax);

  Geometry& g_;
  Rng& rng_;
  const IndoorSceneConfig& cfg_;
  const MeshLibrary& lib_;
  std::map<std::string, int>& counts_;
};

}  // namespace spherenet::synth::indoor
