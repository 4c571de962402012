// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Ray casting for the synthetic scanners: analytic primitives (convex polytopes = boxes with bevelled edges,
// wedges; capped cone frusta = cylinders / cones; ellipsoids = spheres) and triangle meshes with their own BVH,
// all under one top-level BVH. Rays may have unnormalised directions: the depth camera casts d = R * (x, y, 1)
// so that the hit parameter t is the depth z directly.
#include <Eigen/Core>
#include <Eigen/StdVector>

#include <memory>
#include <vector>

namespace spherenet::synth {

struct TriangleMesh;

struct Ray {
  Eigen::Vector3f origin;
  Eigen::Vector3f direction;  ///< need not be unit length; t is measured in units of |direction|
  float t_min = 1e-4f;
  float t_max = 1e30f;
};

struct Hit {
  float t = -1.f;                                     ///< < 0: no hit
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();  ///< unit, world frame, not oriented towards the ray
  int shape = -1;                                     ///< index of the shape in the Geometry
  bool valid() const { return t >= 0.f; }
};

/// Axis-aligned box; empty when lo > hi.
struct Aabb {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f);
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(-1e30f);
  void extend(const Eigen::Vector3f& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  void extend(const Aabb& b) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  Eigen::Vector3f center() const { return 0.5f * (lo + hi); }
  bool empty() const { return (lo.array() > hi.array()).any(); }
};

/// Bounding volume hierarchy over boxes (median split on the longest centroid axis, depth-first layout).
struct Bvh {
  struct Node {
    Aabb box;
    int start = 0;  ///< leaf: first index into `order`; inner: index of the right child (left = this + 1)
    int count = 0;  ///< leaf: number of items (> 0); inner: 0
  };
  std::vector<Node> nodes;
  std::vector<int> order;  ///< item indices, grouped by leaf
  void build(const std::vector<Aabb>& boxes, int max_leaf_items = 4);
};

/// A triangle mesh prepared for ray casting (in its own local frame).
class MeshShape {
 public:
  explicit MeshShape(const TriangleMesh& mesh);
  /// Closest hit with t in (ray.t_min, ray.t_max); sets hit.t and the unnormalised local normal.
  bool intersect(const Ray& ray, float& t, Eigen::Vector3f& normal) const;
  const Aabb& bounds() const { return bounds_; }
  std::size_t triangles() const { return v0_.size(); }

 private:
  using Vec3s = std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>>;
  Vec3s v0_, e1_, e2_;
  Bvh bvh_;
  Aabb bounds_;
};

/// Rigid placement (+ optional scale) of a primitive: p_world = R * (scale .* p_local) + t.
struct Placement {
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t = Eigen::Vector3f::Zero();
  Eigen::Vector3f scale = Eigen::Vector3f::Ones();
};

/// The scene as seen by the scanners: a flat list of primitives under one BVH. Add shapes, then build().
class Geometry {
 public:
  /// Box with half extents `half` in its local frame; `bevel` > 0 chamfers all 12 edges by that width (metres).
  int add_box(const Placement& pose, const Eigen::Vector3f& half, float bevel = 0.f);
  /// Convex polytope {x : n_k . x <= d_k} given as (n, d) rows in the local frame (must be bounded).
  int add_polytope(const Placement& pose,
                   const std::vector<Eigen::Vector4f, Eigen::aligned_allocator<Eigen::Vector4f>>& planes);
  /// Capped cone frustum along local z from -half_height (radius r_bottom) to +half_height (radius r_top).
  int add_frustum(const Placement& pose, float r_bottom, float r_top, float half_height);
  /// Cylinder = frustum with equal radii.
  int add_cylinder(const Placement& pose, float radius, float half_height) {
    return add_frustum(pose, radius, radius, half_height);
  }
  /// Ellipsoid: unit sphere scaled by pose.scale (radii).
  int add_ellipsoid(const Placement& pose);
  /// Mesh instance; the mesh is shared between instances. pose.scale must be uniform.
  int add_mesh(const Placement& pose, std::shared_ptr<const MeshShape> mesh);

  void build();
  /// Closest hit along the ray (build() must have been called).
  Hit intersect(const Ray& ray) const;

  std::size_t size() const { return shapes_.size(); }
  const Aabb& shape_bounds(int i) const { return shapes_[i].world_box; }
  Aabb bounds() const;

 private:
  enum class Kind { Polytope, Frustum, Ellipsoid, Mesh };
  struct Shape {
    Kind kind = Kind::Polytope;
    Eigen::Matrix3f A = Eigen::Matrix3f::Identity();  ///< world -> local linear part (inverse of R * diag(scale))
    Eigen::Vector3f b = Eigen::Vector3f::Zero();      ///< world -> local offset
    int plane_begin = 0, plane_count = 0;
    float r0 = 0, r1 = 0, half_h = 0;
    std::shared_ptr<const MeshShape> mesh;
    Aabb world_box;
  };
  int add_shape(Shape s, const Placement& pose, const Aabb& local_box);
  bool intersect_shape(const Shape& s, const Ray& world_ray, float& t, Eigen::Vector3f& n) const;

  std::vector<Shape> shapes_;
  std::vector<Eigen::Vector4f, Eigen::aligned_allocator<Eigen::Vector4f>> planes_;
  Bvh bvh_;
  bool built_ = false;
};

}  // namespace spherenet::synth
