// SPDX-License-Identifier: BSD-3-Clause
// Analytic primitives + triangle BVH. Every primitive is intersected in its local frame; the world ray is mapped
// with x_local = A x_world + b, which keeps t unchanged (directions are not renormalised).
#include <spherenet/synth/mesh.hpp>
#include <spherenet/synth/raycast.hpp>
#include <spherenet/types.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace spherenet::synth {
namespace {

// Slab test; returns the entry distance or +inf when missed.
inline float ray_box(const Aabb& b, const Eigen::Vector3f& o, const Eigen::Vector3f& inv, float tmin, float tmax) {
  for (int a = 0; a < 3; ++a) {
    float t0 = (b.lo[a] - o[a]) * inv[a];
    float t1 = (b.hi[a] - o[a]) * inv[a];
    if (t0 > t1) std::swap(t0, t1);
    tmin = t0 > tmin ? t0 : tmin;  // written so that NaN (0 * inf) leaves the bound unchanged
    tmax = t1 < tmax ? t1 : tmax;
    if (tmin > tmax) return INFINITY;
  }
  return tmin;
}

float half_area(const Aabb& b) {
  const Eigen::Vector3f e = (b.hi - b.lo).cwiseMax(0.f);
  return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
}

// Binned SAH split (16 bins on the longest centroid axis); falls back to a median split when SAH finds nothing.
void build_range(Bvh& bvh, const std::vector<Aabb>& boxes,
                 const std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>>& centers, int begin,
                 int end, int max_leaf) {
  const int node_index = static_cast<int>(bvh.nodes.size());
  bvh.nodes.emplace_back();
  Aabb box, cbox;
  for (int i = begin; i < end; ++i) {
    box.extend(boxes[bvh.order[i]]);
    cbox.extend(centers[bvh.order[i]]);
  }
  bvh.nodes[node_index].box = box;
  const Eigen::Vector3f ext = cbox.hi - cbox.lo;
  int axis;
  const float longest = ext.maxCoeff(&axis);
  const int n = end - begin;
  if (n <= max_leaf || longest <= 0.f) {
    bvh.nodes[node_index].start = begin;
    bvh.nodes[node_index].count = n;
    return;
  }
  constexpr int kBins = 16;
  Aabb bin_box[kBins];
  int bin_count[kBins] = {0};
  auto bin_of = [&](int item) {
    const int b = static_cast<int>(kBins * (centers[item][axis] - cbox.lo[axis]) / longest);
    return std::min(kBins - 1, std::max(0, b));
  };
  for (int i = begin; i < end; ++i) {
    const int b = bin_of(bvh.order[i]);
    bin_box[b].extend(boxes[bvh.order[i]]);
    ++bin_count[b];
  }
  float right_area[kBins];
  int right_count[kBins];
  Aabb acc;
  int cnt = 0;
  for (int b = kBins - 1; b > 0; --b) {
    acc.extend(bin_box[b]);
    cnt += bin_count[b];
    right_area[b] = cnt ? half_area(acc) : 0.f;
    right_count[b] = cnt;
  }
  float best_cost = 1e30f;
  int best_split = -1;
  acc = Aabb();
  cnt = 0;
  for (int b = 0; b < kBins - 1; ++b) {
    acc.extend(bin_box[b]);
    cnt += bin_count[b];
    if (cnt == 0 || right_count[b + 1] == 0) continue;
    const float cost = half_area(acc) * cnt + right_area[b + 1] * right_count[b + 1];
    if (cost < best_cost) {
      best_cost = cost;
      best_split = b;
    }
  }
  int mid;
  const float leaf_cost = half_area(box) * n;
  if (best_split >= 0 && (best_cost < leaf_cost || n > 4 * max_leaf)) {
    mid = static_cast<int>(std::partition(bvh.order.begin() + begin, bvh.order.begin() + end,
                                          [&](int item) { return bin_of(item) <= best_split; }) -
                           bvh.order.begin());
  } else if (n <= 4 * max_leaf) {
    bvh.nodes[node_index].start = begin;
    bvh.nodes[node_index].count = n;
    return;
  } else {
    mid = (begin + end) / 2;
    std::nth_element(bvh.order.begin() + begin, bvh.order.begin() + mid, bvh.order.begin() + end, [&](int a, int b) {
      return centers[a][axis] < centers[b][axis] || (centers[a][axis] == centers[b][axis] && a < b);
    });
  }
  if (mid == begin || mid == end) mid = (begin + end) / 2;
  build_range(bvh, boxes, centers, begin, mid, max_leaf);
  bvh.nodes[node_index].start = static_cast<int>(bvh.nodes.size());  // right child
  build_range(bvh, boxes, centers, mid, end, max_leaf);
}

// Visits leaves front to back; `leaf(item, t_max)` may shrink t_max.
template <class LeafFn>
void traverse(const Bvh& bvh, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tmin, float& tmax,
              LeafFn&& leaf) {
  if (bvh.nodes.empty()) return;
  const Eigen::Vector3f inv = d.cwiseInverse();
  int stack[64];
  int sp = 0;
  int node = 0;
  if (ray_box(bvh.nodes[0].box, o, inv, tmin, tmax) == INFINITY) return;
  while (true) {
    const Bvh::Node& n = bvh.nodes[node];
    if (n.count > 0) {
      for (int i = n.start; i < n.start + n.count; ++i) leaf(bvh.order[i], tmax);
    } else {
      int c0 = node + 1, c1 = n.start;
      float t0 = ray_box(bvh.nodes[c0].box, o, inv, tmin, tmax);
      float t1 = ray_box(bvh.nodes[c1].box, o, inv, tmin, tmax);
      if (t1 < t0) {
        std::swap(t0, t1);
        std::swap(c0, c1);
      }
      if (t0 != INFINITY) {
        if (t1 != INFINITY && sp < 64) stack[sp++] = c1;
        node = c0;
        continue;
      }
    }
    // pop, skipping nodes that are now farther than the closest hit
    bool found = false;
    while (sp > 0) {
      const int c = stack[--sp];
      if (ray_box(bvh.nodes[c].box, o, inv, tmin, tmax) != INFINITY) {
        node = c;
        found = true;
        break;
      }
    }
    if (!found) return;
  }
}

}  // namespace

void Bvh::build(const std::vector<Aabb>& boxes, int max_leaf_items) {
  nodes.clear();
  order.resize(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  if (boxes.empty()) return;
  std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>> centers(boxes.size());
  for (std::size_t i = 0; i < boxes.size(); ++i) centers[i] = boxes[i].center();
  nodes.reserve(2 * boxes.size() / std::max(1, max_leaf_items) + 2);
  build_range(*this, boxes, centers, 0, static_cast<int>(boxes.size()), max_leaf_items);
}

// ------------------------------------------------------------------ mesh

MeshShape::MeshShape(const TriangleMesh& mesh) {
  std::vector<Aabb> boxes;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3f& a = mesh.vertices[f[0]];
    const Eigen::Vector3f& b = mesh.vertices[f[1]];
    const Eigen::Vector3f& c = mesh.vertices[f[2]];
    if ((b - a).cross(c - a).squaredNorm() <= 0.f) continue;  // degenerate: never hit
    v0_.push_back(a);
    e1_.push_back(b - a);
    e2_.push_back(c - a);
    Aabb box;
    box.extend(a);
    box.extend(b);
    box.extend(c);
    boxes.push_back(box);
    bounds_.extend(box);
  }
  if (v0_.empty()) throw InputError("mesh '" + mesh.name + "' has only degenerate triangles");
  bvh_.build(boxes, 4);
  // store triangles in leaf order for cache locality
  Vec3s v0(v0_.size()), e1(v0_.size()), e2(v0_.size());
  for (std::size_t i = 0; i < bvh_.order.size(); ++i) {
    v0[i] = v0_[bvh_.order[i]];
    e1[i] = e1_[bvh_.order[i]];
    e2[i] = e2_[bvh_.order[i]];
    bvh_.order[i] = static_cast<int>(i);
  }
  v0_.swap(v0);
  e1_.swap(e1);
  e2_.swap(e2);
}

bool MeshShape::intersect(const Ray& ray, float& t_out, Eigen::Vector3f& normal) const {
  float tmax = ray.t_max;
  int best = -1;
  traverse(bvh_, ray.origin, ray.direction, ray.t_min, tmax, [&](int i, float& tm) {
    // Moller-Trumbore
    const Eigen::Vector3f p = ray.direction.cross(e2_[i]);
    const float det = e1_[i].dot(p);
    if (std::fabs(det) < 1e-20f) return;
    const float inv = 1.f / det;
    const Eigen::Vector3f s = ray.origin - v0_[i];
    const float u = s.dot(p) * inv;
    if (u < 0.f || u > 1.f) return;
    const Eigen::Vector3f q = s.cross(e1_[i]);
    const float v = ray.direction.dot(q) * inv;
    if (v < 0.f || u + v > 1.f) return;
    const float t = e2_[i].dot(q) * inv;
    if (t > ray.t_min && t < tm) {
      tm = t;
      best = i;
    }
  });
  if (best < 0) return false;
  t_out = tmax;
  normal = e1_[best].cross(e2_[best]);
  return true;
}

// ------------------------------------------------------------------ geometry

int Geometry::add_shape(Shape s, const Placement& pose, const Aabb& local_box) {
  if ((pose.scale.array() <= 0.f).any() || !pose.scale.allFinite() || !pose.t.allFinite())
    throw InputError("shape with non-positive or non-finite scale / position");
  const Eigen::Matrix3f M = pose.R * pose.scale.asDiagonal();  // local -> world linear part
  s.A = M.inverse();
  s.b = -s.A * pose.t;
  for (int k = 0; k < 8; ++k) {  // world box from the 8 transformed local corners
    const Eigen::Vector3f c((k & 1) ? local_box.hi.x() : local_box.lo.x(),
                            (k & 2) ? local_box.hi.y() : local_box.lo.y(),
                            (k & 4) ? local_box.hi.z() : local_box.lo.z());
    s.world_box.extend(M * c + pose.t);
  }
  shapes_.push_back(std::move(s));
  built_ = false;
  return static_cast<int>(shapes_.size()) - 1;
}

int Geometry::add_box(const Placement& pose, const Eigen::Vector3f& half, float bevel) {
  if ((half.array() <= 0.f).any()) throw InputError("box with non-positive half extent");
  std::vector<Eigen::Vector4f, Eigen::aligned_allocator<Eigen::Vector4f>> planes;
  for (int a = 0; a < 3; ++a)
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      Eigen::Vector4f p = Eigen::Vector4f::Zero();
      p[a] = static_cast<float>(sgn);
      p[3] = half[a];
      planes.push_back(p);
    }
  const float b = std::min(bevel, 0.45f * half.minCoeff());
  if (b > 0.f) {
    const float r2 = 1.f / std::sqrt(2.f), r3 = 1.f / std::sqrt(3.f);
    for (int a = 0; a < 3; ++a) {  // 12 edge chamfers: 45 degree planes removing b from both faces
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      for (int su = -1; su <= 1; su += 2)
        for (int sv = -1; sv <= 1; sv += 2) {
          Eigen::Vector4f p = Eigen::Vector4f::Zero();
          p[u] = su * r2;
          p[v] = sv * r2;
          p[3] = (half[u] + half[v] - b) * r2;
          planes.push_back(p);
        }
    }
    for (int k = 0; k < 8; ++k) {  // 8 corner facets through the chamfer ends
      const Eigen::Vector3f s((k & 1) ? 1.f : -1.f, (k & 2) ? 1.f : -1.f, (k & 4) ? 1.f : -1.f);
      planes.emplace_back(s.x() * r3, s.y() * r3, s.z() * r3, (half.sum() - 2.f * b) * r3);
    }
  }
  return add_polytope(pose, planes);
}

int Geometry::add_polytope(const Placement& pose,
                           const std::vector<Eigen::Vector4f, Eigen::aligned_allocator<Eigen::Vector4f>>& planes) {
  if (planes.size() < 4) throw InputError("polytope needs at least 4 planes");
  Shape s;
  s.kind = Kind::Polytope;
  s.plane_begin = static_cast<int>(planes_.size());
  s.plane_count = static_cast<int>(planes.size());
  // Conservative local box: the extent along each axis from the axis planes (callers always include them).
  Aabb box;
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(1e30f), lo = Eigen::Vector3f::Constant(-1e30f);
  for (const auto& p : planes) {
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3f n = p.head<3>();
      if (std::fabs(n[a]) > 0.999f && n.norm() < 1.001f) {
        if (n[a] > 0)
          hi[a] = std::min(hi[a], p[3]);
        else
          lo[a] = std::max(lo[a], -p[3]);
      }
    }
    planes_.push_back(p);
  }
  if ((hi.array() > 1e29f).any() || (lo.array() < -1e29f).any())
    throw InputError("polytope must include the six axis-aligned bounding planes");
  box.extend(lo);
  box.extend(hi);
  return add_shape(std::move(s), pose, box);
}

int Geometry::add_frustum(const Placement& pose, float r_bottom, float r_top, float half_height) {
  if (r_bottom < 0.f || r_top < 0.f || std::max(r_bottom, r_top) <= 0.f || half_height <= 0.f)
    throw InputError("frustum with invalid radii / height");
  Shape s;
  s.kind = Kind::Frustum;
  s.r0 = r_bottom;
  s.r1 = r_top;
  s.half_h = half_height;
  const float r = std::max(r_bottom, r_top);
  Aabb box;
  box.extend(Eigen::Vector3f(-r, -r, -half_height));
  box.extend(Eigen::Vector3f(r, r, half_height));
  return add_shape(std::move(s), pose, box);
}

int Geometry::add_ellipsoid(const Placement& pose) {
  Shape s;
  s.kind = Kind::Ellipsoid;
  Aabb box;
  box.extend(Eigen::Vector3f::Constant(-1.f));
  box.extend(Eigen::Vector3f::Constant(1.f));
  return add_shape(std::move(s), pose, box);
}

int Geometry::add_mesh(const Placement& pose, std::shared_ptr<const MeshShape> mesh) {
  if (!mesh) throw InputError("null mesh");
  if (std::fabs(pose.scale.x() - pose.scale.y()) > 1e-6f * pose.scale.x() ||
      std::fabs(pose.scale.x() - pose.scale.z()) > 1e-6f * pose.scale.x())
    throw InputError("mesh instances need a uniform scale");
  Shape s;
  s.kind = Kind::Mesh;
  const Aabb box = mesh->bounds();
  s.mesh = std::move(mesh);
  return add_shape(std::move(s), pose, box);
}

void Geometry::build() {
  std::vector<Aabb> boxes;
  boxes.reserve(shapes_.size());
  for (const auto& s : shapes_) boxes.push_back(s.world_box);
  bvh_.build(boxes, 2);
  built_ = true;
}

Aabb Geometry::bounds() const {
  Aabb b;
  for (const auto& s : shapes_) b.extend(s.world_box);
  return b;
}

namespace {

using Vec3f = Eigen::Vector3f;

// Intersections in a shape's local frame: ray o + t d, accepted for tmin < t < tmax. Each returns the
// hit's t and local (unnormalised) normal.

// A convex polytope, the intersection of half-spaces n.x <= w (planes: n, w) [count planes].
bool hit_polytope(const Eigen::Vector4f* planes, int count, const Vec3f& o, const Vec3f& d, float tmin, float tmax,
                  float& t_hit, Vec3f& n_local) {
  float t_enter = -INFINITY, t_exit = INFINITY;
  int enter_plane = -1;
  for (int k = 0; k < count; ++k) {
    const Vec3f n = planes[k].head<3>();
    const float denom = n.dot(d);
    const float dist = planes[k][3] - n.dot(o);
    if (denom == 0.f) {
      if (dist < 0.f) return false;
      continue;
    }
    const float t = dist / denom;
    if (denom < 0.f) {
      if (t > t_enter) {
        t_enter = t;
        enter_plane = k;
      }
    } else if (t < t_exit)
      t_exit = t;
    if (t_enter > t_exit) return false;
  }
  // A ray starting inside the solid is ignored (cameras never start inside objects).
  if (enter_plane < 0 || t_enter <= tmin || t_enter >= tmax) return false;
  t_hit = t_enter;
  n_local = planes[enter_plane].head<3>();
  return true;
}

// A frustum of a cone along z, |z| <= h, radius r0 at z = -h and r1 at z = h: the side, then the caps.
bool hit_frustum(float h, float r0, float r1, const Vec3f& o, const Vec3f& d, float tmin, float tmax, float& t_hit,
                 Vec3f& n_local) {
  t_hit = INFINITY;
  const float k = (r1 - r0) / (2.f * h);
  const float a = 0.5f * (r0 + r1);
  const float w = a + k * o.z();
  const float A = d.x() * d.x() + d.y() * d.y() - k * k * d.z() * d.z();
  const float B = 2.f * (o.x() * d.x() + o.y() * d.y() - k * d.z() * w);
  const float C = o.x() * o.x() + o.y() * o.y() - w * w;
  if (std::fabs(A) > 1e-12f) {
    const float disc = B * B - 4.f * A * C;
    if (disc >= 0.f) {
      const float sq = std::sqrt(disc);
      const float r[2] = {(-B - sq) / (2.f * A), (-B + sq) / (2.f * A)};
      for (float t : r) {
        const float z = o.z() + t * d.z();
        if (t > tmin && t < tmax && t < t_hit && z >= -h && z <= h && a + k * z >= 0.f) {
          t_hit = t;
          const Vec3f p = o + t * d;
          n_local = Vec3f(p.x(), p.y(), -k * (a + k * z));
        }
      }
    }
  }
  if (d.z() != 0.f) {  // caps
    for (int c = 0; c < 2; ++c) {
      const float zc = c ? h : -h, rc = c ? r1 : r0;
      const float t = (zc - o.z()) / d.z();
      if (t > tmin && t < tmax && t < t_hit) {
        const Vec3f p = o + t * d;
        if (p.x() * p.x() + p.y() * p.y() <= rc * rc) {
          t_hit = t;
          n_local = Vec3f(0, 0, c ? 1.f : -1.f);
        }
      }
    }
  }
  return t_hit != INFINITY;
}

// The unit sphere (an ellipsoid's local frame).
bool hit_unit_sphere(const Vec3f& o, const Vec3f& d, float tmin, float tmax, float& t_hit, Vec3f& n_local) {
  const float A = d.squaredNorm(), B = 2.f * o.dot(d), C = o.squaredNorm() - 1.f;
  const float disc = B * B - 4.f * A * C;
  if (disc < 0.f) return false;
  const float t = (-B - std::sqrt(disc)) / (2.f * A);  // near root only: cameras are outside
  if (t <= tmin || t >= tmax) return false;
  t_hit = t;
  n_local = o + t * d;
  return true;
}

}  // namespace

bool Geometry::intersect_shape(const Shape& s, const Ray& wr, float& t_out, Eigen::Vector3f& n_out) const {
  const Eigen::Vector3f o = s.A * wr.origin + s.b;
  const Eigen::Vector3f d = s.A * wr.direction;
  const float tmin = wr.t_min, tmax = wr.t_max;
  Eigen::Vector3f n_local = Eigen::Vector3f::UnitZ();
  float t_hit = INFINITY;
  bool hit = false;
  switch (s.kind) {
    case Kind::Polytope:
      hit = hit_polytope(planes_.data() + s.plane_begin, s.plane_count, o, d, tmin, tmax, t_hit, n_local);
      break;
    case Kind::Frustum: hit = hit_frustum(s.half_h, s.r0, s.r1, o, d, tmin, tmax, t_hit, n_local); break;
    case Kind::Ellipsoid: hit = hit_unit_sphere(o, d, tmin, tmax, t_hit, n_local); break;
    case Kind::Mesh: {
      Ray lr{o, d, tmin, tmax};
      hit = s.mesh->intersect(lr, t_hit, n_local);
      break;
    }
  }
  if (!hit) return false;
  t_out = t_hit;
  n_out = s.A.transpose() * n_local;  // inverse transpose of the local -> world map
  return true;
}

Hit Geometry::intersect(const Ray& ray) const {
  if (!built_) throw std::logic_error("Geometry::intersect before build()");
  Hit hit;
  float tmax = ray.t_max;
  Eigen::Vector3f n_best = Eigen::Vector3f::UnitZ();
  int best = -1;
  traverse(bvh_, ray.origin, ray.direction, ray.t_min, tmax, [&](int i, float& tm) {
    Ray r = ray;
    r.t_max = tm;
    float t;
    Eigen::Vector3f n;
    if (intersect_shape(shapes_[i], r, t, n) && t < tm) {
      tm = t;
      best = i;
      n_best = n;
    }
  });
  if (best >= 0) {
    hit.t = tmax;
    hit.normal = n_best.normalized();
    hit.shape = best;
  }
  return hit;
}

}  // namespace spherenet::synth
