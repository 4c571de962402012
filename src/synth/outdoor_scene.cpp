// SPDX-License-Identifier: BSD-3-Clause
// Outdoor street scene generator. A Manhattan grid (pitch P, streets along x = iP and y = jP) on a terrain of two
// long sinusoids; only the streets the route uses (and the streets meeting it at its intersections) are
// furnished, since nothing else is in LiDAR range. The ground is one triangle mesh whose grid contains the curb
// lines, so the 12 cm curb step is a sharp vertical face.
#include <spherenet/synth/mesh.hpp>
#include <spherenet/synth/outdoor_scene.hpp>
#include <spherenet/types.hpp>

#include <spherenet/util/random.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <tuple>
#include <utility>

namespace spherenet::synth {

void OutdoorSceneConfig::validate() const {
  if (!(road_width >= 5 && road_width <= 40)) throw InputError("road width must be in [5, 40] m");
  if (!(sidewalk_width >= 0.5 && sidewalk_width <= 10)) throw InputError("sidewalk width must be in [0.5, 10] m");
  if (!(min_block >= road_width + 2 * sidewalk_width + 20) || !(max_block >= min_block) || max_block > 500)
    throw InputError("block pitch: need road + 2 sidewalks + 20 m <= min_block <= max_block <= 500 m");
  if (!(curb_height >= 0 && curb_height <= 0.5)) throw InputError("curb height must be in [0, 0.5] m");
  if (!(slope >= 0 && slope <= 0.15)) throw InputError("slope must be in [0, 0.15]");
  for (double p : {turn_probability, building_probability, car_density})
    if (!(p >= 0 && p <= 1))
      throw InputError("turn probability, building probability and car density must be in [0, 1]");
  if (!(min_building_height >= 2) || !(max_building_height >= min_building_height) || max_building_height > 200)
    throw InputError("building heights: need 2 <= min <= max <= 200 m");
  if (!(tree_spacing >= 3)) throw InputError("tree spacing must be >= 3 m");
  if (!(pole_spacing >= 5)) throw InputError("pole spacing must be >= 5 m");
  if (!(ground_resolution >= 0.25 && ground_resolution <= 20))
    throw InputError("ground resolution must be in [0.25, 20] m");
}

double StreetRoute::length() const {
  double L = 0;
  for (std::size_t i = 1; i < nodes.size(); ++i) L += (nodes[i] - nodes[i - 1]).norm();
  return L;
}

double OutdoorScene::terrain(double x, double y) const {
  return a1 * std::sin(k1.x() * x + k1.y() * y + p1) + a2 * std::sin(k2.x() * x + k2.y() * y + p2);
}

Eigen::Vector2d OutdoorScene::terrain_gradient(double x, double y) const {
  return a1 * std::cos(k1.x() * x + k1.y() * y + p1) * k1 + a2 * std::cos(k2.x() * x + k2.y() * y + p2) * k2;
}

namespace {

using Vec3 = Eigen::Vector3d;

// One furnished side of a block: s along the street (0 .. length), d into the block from the curb line.
struct Side {
  Vec3 origin, t, n;  // origin on the curb line at z = 0; t, n horizontal unit vectors
  double length = 0;
};

class Builder {
 public:
  Builder(OutdoorScene& scene, Rng& rng, const OutdoorSceneConfig& cfg) : sc_(scene), rng_(rng), cfg_(cfg) {}

  double ground(const Side& sd, double s, double d) const {
    const Vec3 p = sd.origin + s * sd.t + d * sd.n;
    return sc_.terrain(p.x(), p.y()) + (d > 0 ? cfg_.curb_height : 0.0);
  }
  Vec3 at(const Side& sd, double s, double d, double z) const {
    return sd.origin + s * sd.t + d * sd.n + Vec3(0, 0, z);
  }
  // Rotation with local x along t, local z up (proper: y = z x t).
  static Eigen::Matrix3f frame(const Vec3& t, const Vec3& up = Vec3::UnitZ()) {
    const Vec3 x = (t - t.dot(up) * up).normalized();
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = up.cross(x);
    R.col(2) = up;
    return R.cast<float>();
  }
  void box(const Vec3& centre, const Eigen::Matrix3f& R, const Vec3& half, float refl, float bevel = 0.f) {
    Placement p;
    p.R = R;
    p.t = centre.cast<float>();
    add(sc_.geometry.add_box(p, half.cast<float>(), bevel), refl);
  }
  // Box from a to b (centre line), with the given width (horizontal) and height (vertical) cross section.
  void beam(const Vec3& a, const Vec3& b, double width, double height, float refl) {
    const Vec3 d = b - a;
    const Vec3 side = Vec3::UnitZ().cross(d).normalized();
    Eigen::Matrix3d R;
    R.col(0) = d.normalized();
    R.col(1) = side;
    R.col(2) = R.col(0).cross(side);
    box(0.5 * (a + b), R.cast<float>(), Vec3(0.5 * d.norm(), 0.5 * width, 0.5 * height), refl);
  }
  void cylinder(const Vec3& base, double r, double h, float refl) {
    Placement p;
    p.t = (base + Vec3(0, 0, 0.5 * h)).cast<float>();
    add(sc_.geometry.add_cylinder(p, static_cast<float>(r), static_cast<float>(0.5 * h)), refl);
  }
  void ellipsoid(const Vec3& c, const Vec3& radii, float refl) {
    Placement p;
    p.t = c.cast<float>();
    p.scale = radii.cast<float>();
    add(sc_.geometry.add_ellipsoid(p), refl);
  }
  void count(const std::string& k) { ++sc_.counts[k]; }

  void building_row(const Side& sd);
  void fence(const Side& sd);
  void trees(const Side& sd);
  void poles(const Side& sd);
  void cars(const Side& sd);
  void car(const Vec3& centre_ground, const Vec3& dir);
  void ground_mesh(double x0, double y0, double x1, double y1);

 private:
  void add(int shape, float refl) {
    if (static_cast<int>(sc_.reflectance.size()) <= shape) sc_.reflectance.resize(shape + 1, 0.3f);
    sc_.reflectance[shape] = refl;
  }
  OutdoorScene& sc_;
  Rng& rng_;
  const OutdoorSceneConfig& cfg_;
};

void Builder::building_row(const Side& sd) {
  const double sw = cfg_.sidewalk_width;
  double s = rng_.uniform(0.0, 4.0);
  const Eigen::Matrix3f R = frame(sd.t);
  while (s < sd.length - 6) {
    if (rng_.chance(0.15)) s += rng_.uniform(3.0, 10.0);  // driveway / passage
    const double w = std::min(rng_.uniform(8.0, 30.0), sd.length - s);
    if (w < 5) break;
    const double h = rng_.uniform(cfg_.min_building_height, cfg_.max_building_height);
    const double setback = rng_.chance(0.5) ? 0.0 : rng_.uniform(0.3, 2.0);
    const double depth = rng_.uniform(10.0, 18.0);
    const double d0 = sw + setback;
    double zmin = 1e30;
    for (double a : {s, s + w})
      for (double b : {d0, d0 + depth}) zmin = std::min(zmin, ground(sd, a, b));
    const double z0 = zmin - 0.5, z1 = zmin + h;
    const float refl = static_cast<float>(rng_.uniform(0.2, 0.6));
    box(at(sd, s + 0.5 * w, d0 + 0.5 * depth, 0.5 * (z0 + z1)), R, Vec3(0.5 * w, 0.5 * depth, 0.5 * (z1 - z0)), refl);
    count("buildings");
    const double floor_h = rng_.uniform(2.9, 3.6);
    if (rng_.chance(0.4)) {  // floor ledges
      const double out = rng_.uniform(0.12, 0.35);
      for (double z = zmin + floor_h; z < z1 - 1.0; z += floor_h)
        box(at(sd, s + 0.5 * w, d0 - 0.5 * out, z), R, Vec3(0.5 * w, 0.5 * out, 0.12), refl);
      count("facade_ledges");
    }
    if (rng_.chance(0.3)) {  // pilasters
      const double step = rng_.uniform(3.5, 6.0), out = rng_.uniform(0.12, 0.3);
      for (double a = s + 0.3; a < s + w - 0.2; a += step)
        box(at(sd, a, d0 - 0.5 * out, 0.5 * (z0 + z1)), R, Vec3(0.25, 0.5 * out, 0.5 * (z1 - z0)), refl);
      count("facade_pilasters");
    }
    if (rng_.chance(0.25) && h > 2 * floor_h) {  // balconies with a solid railing
      const double step = rng_.uniform(4.0, 6.5), deep = rng_.uniform(0.9, 1.5);
      const float rr = static_cast<float>(rng_.uniform(0.2, 0.7));
      for (double z = zmin + floor_h; z < z1 - floor_h; z += floor_h)
        for (double a = s + 0.5 * step; a + 1.3 < s + w; a += step) {
          box(at(sd, a, d0 - 0.5 * deep, z), R, Vec3(1.2, 0.5 * deep, 0.08), refl);
          box(at(sd, a, d0 - deep + 0.03, z + 0.5), R, Vec3(1.2, 0.03, 0.45), rr);
        }
      count("facade_balconies");
    }
    if (rng_.chance(0.3)) {  // entrance canopy
      box(at(sd, s + rng_.uniform(0.3, 0.7) * w, d0 - 0.7, zmin + 2.8), R, Vec3(1.2, 0.7, 0.08), refl);
    }
    s += w;
  }
}

void Builder::fence(const Side& sd) {
  const double d = cfg_.sidewalk_width + 0.3;
  const bool wall = rng_.chance(0.4);
  const double height = wall ? rng_.uniform(1.0, 2.2) : rng_.uniform(1.0, 1.8);
  const float refl = static_cast<float>(rng_.uniform(0.2, 0.6));
  const double step = wall ? 5.0 : 2.5;
  for (double s = 1.0; s + step < sd.length - 1.0; s += step) {
    const double g0 = ground(sd, s, d), g1 = ground(sd, s + step, d);
    if (wall) {
      beam(at(sd, s, d, g0 + 0.5 * height - 0.2), at(sd, s + step, d, g1 + 0.5 * height - 0.2), 0.2, height + 0.4,
           refl);
    } else {
      box(at(sd, s, d, g0 + 0.5 * height), frame(sd.t), Vec3(0.04, 0.04, 0.5 * height), refl);
      for (double f : {0.35, 0.9})
        beam(at(sd, s, d, g0 + f * height), at(sd, s + step, d, g1 + f * height), 0.04, 0.06, refl);
    }
  }
  count(wall ? "walls" : "fences");
  // the open lot behind: a shed or two and some trees
  for (int k = rng_.integer(0, 2); k > 0; --k) {
    const double s = rng_.uniform(8.0, sd.length - 8.0), dd = d + rng_.uniform(4.0, 15.0);
    const Vec3 half(rng_.uniform(1.5, 4.0), rng_.uniform(1.5, 3.0), rng_.uniform(1.1, 1.8));
    box(at(sd, s, dd, ground(sd, s, dd) + half.z() - 0.2), frame(sd.t), half,
        static_cast<float>(rng_.uniform(0.2, 0.6)), 0.05f);
    count("sheds");
  }
}

void Builder::trees(const Side& sd) {
  for (double s = rng_.uniform(2.0, cfg_.tree_spacing); s < sd.length - 2.0;
       s += cfg_.tree_spacing * rng_.uniform(0.7, 1.3)) {
    const double d = rng_.uniform(0.8, std::max(0.9, cfg_.sidewalk_width - 0.8));
    const double trunk = rng_.uniform(2.0, 3.5), r = rng_.uniform(0.1, 0.22);
    const Vec3 base = at(sd, s, d, ground(sd, s, d) - 0.1);
    cylinder(base, r, trunk + 0.6, 0.3f);
    const double rh = rng_.uniform(1.5, 3.0), rz = rng_.uniform(1.3, 2.5);
    ellipsoid(base + Vec3(0, 0, trunk + 0.7 * rz), Vec3(rh, rh * rng_.uniform(0.8, 1.2), rz),
              static_cast<float>(rng_.uniform(0.35, 0.6)));
    count("trees");
  }
}

void Builder::poles(const Side& sd) {
  for (double s = rng_.uniform(3.0, cfg_.pole_spacing); s < sd.length - 3.0;
       s += cfg_.pole_spacing * rng_.uniform(0.85, 1.15)) {
    const double d = 0.45, h = rng_.uniform(6.0, 8.5);
    const Vec3 base = at(sd, s, d, ground(sd, s, d) - 0.1);
    cylinder(base, 0.08, h, 0.45f);
    const Vec3 top = base + Vec3(0, 0, h - 0.1), tip = top - 1.6 * sd.n;
    beam(top, tip, 0.08, 0.08, 0.45f);
    box(tip - 0.2 * sd.n - Vec3(0, 0, 0.1), frame(sd.t), Vec3(0.15, 0.3, 0.08), 0.5f);
    count("lamp_poles");
  }
  if (rng_.chance(0.5)) {  // a traffic sign: thin pole and a retro-reflective plate
    const double s = rng_.uniform(3.0, sd.length - 3.0), d = 0.35;
    const Vec3 base = at(sd, s, d, ground(sd, s, d) - 0.1);
    cylinder(base, 0.035, 2.8, 0.45f);
    box(base + Vec3(0, 0, 2.5) - 0.06 * sd.n, frame(sd.n), Vec3(0.015, 0.3, 0.3), 0.95f);
    count("sign_poles");
  }
}

void Builder::car(const Vec3& c, const Vec3& dir) {
  const Eigen::Vector2d g = sc_.terrain_gradient(c.x(), c.y());
  const Vec3 up = Vec3(-g.x(), -g.y(), 1.0).normalized();
  const Eigen::Matrix3f R = frame(dir, up);
  const Eigen::Matrix3d Rd = R.cast<double>();
  const double L = rng_.uniform(3.8, 4.9), W = rng_.uniform(1.7, 1.9), body = rng_.uniform(0.6, 0.85);
  const float paint = static_cast<float>(rng_.uniform(0.08, 0.85));
  auto local = [&](double x, double y, double z) -> Vec3 { return c + Rd * Vec3(x, y, z); };
  box(local(0, 0, 0.28 + 0.5 * body), R, Vec3(0.5 * L, 0.5 * W, 0.5 * body), paint, 0.08f);
  const bool van = rng_.chance(0.15);
  const double cab = van ? 0.85 * L : rng_.uniform(0.45, 0.6) * L,
               ch = van ? rng_.uniform(0.8, 1.1) : rng_.uniform(0.45, 0.6);
  box(local(-0.05 * L, 0, 0.28 + body + 0.5 * ch), R, Vec3(0.5 * cab, 0.46 * W, 0.5 * ch), paint * 0.7f, 0.15f);
  Eigen::Matrix3d Rw;  // wheel axis along the car's y
  Rw.col(0) = Rd.col(0);
  Rw.col(1) = Rd.col(2);
  Rw.col(2) = -Rd.col(1);
  for (double sx : {-0.32 * L, 0.32 * L})
    for (double sy : {-0.5 * W + 0.12, 0.5 * W - 0.12}) {
      Placement p;
      p.R = Rw.cast<float>();
      p.t = local(sx, sy, 0.32).cast<float>();
      add(sc_.geometry.add_cylinder(p, 0.32f, 0.11f), 0.05f);
    }
  count("cars");
}

void Builder::cars(const Side& sd) {
  // parking strip on the road just outside the curb (d < 0)
  for (double s = rng_.uniform(5.0, 10.0); s < sd.length - 10.0;) {
    if (rng_.chance(cfg_.car_density)) {
      const double d = -rng_.uniform(1.0, 1.25);
      const Vec3 p = at(sd, s + 2.5, d, 0.0);
      const Vec3 dir = (rng_.chance(0.8) ? 1.0 : -1.0) * sd.t;
      car(Vec3(p.x(), p.y(), sc_.terrain(p.x(), p.y())), dir);
      s += rng_.uniform(5.2, 6.5);
    } else {
      s += rng_.uniform(5.5, 9.0);
    }
  }
}

// Tensor-grid heightfield over [x0, x1] x [y0, y1]; grid lines include every curb line (inside the block and
// 1 cm outside it), so the raised blocks have vertical curb faces.
void Builder::ground_mesh(double x0, double y0, double x1, double y1) {
  const double P = sc_.pitch, hw = 0.5 * sc_.road_width, res = cfg_.ground_resolution;
  auto axis = [&](double lo, double hi) {
    std::vector<std::pair<double, bool>> v;  // coordinate, inside a block's range along this axis
    auto inside = [&](double c) {
      const double u = c - std::floor(c / P) * P;
      return u > hw && u < P - hw;
    };
    for (double c = lo; c <= hi + 1e-9; c += res) {
      const double u = c - std::floor(c / P) * P;
      if (std::fabs(u - hw) < 0.05 || std::fabs(u - (P - hw)) < 0.05) continue;  // replaced by the exact curb lines
      v.emplace_back(c, inside(c));
    }
    for (long i = static_cast<long>(std::floor(lo / P)) - 1; i <= static_cast<long>(std::ceil(hi / P)) + 1; ++i) {
      const double a = i * P + hw, b = (i + 1) * P - hw;
      for (auto e : {std::make_pair(a - 0.01, false), std::make_pair(a, true), std::make_pair(b, true),
                     std::make_pair(b + 0.01, false)})
        if (e.first >= lo && e.first <= hi) v.push_back(e);
    }
    std::sort(v.begin(), v.end());
    return v;
  };
  const auto xs = axis(x0, x1), ys = axis(y0, y1);
  TriangleMesh m;
  m.name = "ground";
  const int nx = static_cast<int>(xs.size()), ny = static_cast<int>(ys.size());
  for (const auto& y : ys)
    for (const auto& x : xs)
      m.vertices.emplace_back(
          static_cast<float>(x.first), static_cast<float>(y.first),
          static_cast<float>(sc_.terrain(x.first, y.first) + (x.second && y.second ? cfg_.curb_height : 0.0)));
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      m.faces.emplace_back(a, b, d);
      m.faces.emplace_back(a, d, c);
    }
  add(sc_.geometry.add_mesh(Placement(), std::make_shared<const MeshShape>(m)), 0.25f);
  sc_.counts["ground_triangles"] = static_cast<int>(m.faces.size());
}

// The terrain: the slope budget split over a long and a medium wavelength.
void draw_terrain(OutdoorScene& sc, Rng& rng, double slope) {
  const double l1 = rng.uniform(200.0, 400.0), l2 = rng.uniform(80.0, 160.0);
  const double th1 = rng.uniform(0.0, 2 * M_PI), th2 = rng.uniform(0.0, 2 * M_PI);
  sc.k1 = (2 * M_PI / l1) * Eigen::Vector2d(std::cos(th1), std::sin(th1));
  sc.k2 = (2 * M_PI / l2) * Eigen::Vector2d(std::cos(th2), std::sin(th2));
  sc.a1 = 0.6 * slope / sc.k1.norm();
  sc.a2 = 0.4 * slope / sc.k2.norm();
  sc.p1 = rng.uniform(0.0, 2 * M_PI);
  sc.p2 = rng.uniform(0.0, 2 * M_PI);
}

// Undirected street edges between grid nodes (ax, ay, bx, by), the smaller node first.
using StreetEdges = std::set<std::tuple<int, int, int, int>>;

void add_street(StreetEdges& edges, int ax, int ay, int bx, int by) {
  if (std::make_pair(ax, ay) > std::make_pair(bx, by)) {
    std::swap(ax, bx);
    std::swap(ay, by);
  }
  edges.insert({ax, ay, bx, by});
}

// The route: a grid walk from (0, 0) heading +x, no U-turns. Returns the streets to furnish: the route's
// and every street meeting a route node (seen down the cross streets).
StreetEdges plan_route(OutdoorScene& sc, Rng& rng, double turn_probability, double route_length) {
  const double P = sc.pitch;
  int ix = 0, iy = 0, dx = 1, dy = 0;
  StreetEdges edges;
  sc.route.nodes.emplace_back(0.0, 0.0);
  add_street(edges, -1, 0, 0, 0);  // the street behind the start
  while (sc.route.length() < route_length + P) {
    ix += dx;
    iy += dy;
    sc.route.nodes.emplace_back(ix * P, iy * P);
    if (rng.chance(turn_probability)) {
      const int s = rng.chance(0.5) ? 1 : -1;  // rotate the heading by +-90 deg
      const int ndx = -s * dy, ndy = s * dx;
      dx = ndx;
      dy = ndy;
    }
  }
  for (const auto& nd : sc.route.nodes) {
    const int nx = static_cast<int>(std::lround(nd.x() / P)), ny = static_cast<int>(std::lround(nd.y() / P));
    add_street(edges, nx, ny, nx + 1, ny);
    add_street(edges, nx - 1, ny, nx, ny);
    add_street(edges, nx, ny, nx, ny + 1);
    add_street(edges, nx, ny - 1, nx, ny);
  }
  return edges;
}

// Both sides of every street (buildings or a fence, trees, poles, cars), then the ground mesh under all.
void furnish_streets(OutdoorScene& sc, Rng& rng, const OutdoorSceneConfig& cfg, const StreetEdges& edges) {
  const double P = sc.pitch;
  Builder b(sc, rng, cfg);
  const double hw = 0.5 * cfg.road_width;
  double x0 = 1e30, y0 = 1e30, x1 = -1e30, y1 = -1e30;
  for (const auto& [ax, ay, bx, by] : edges) {
    const Vec3 A(ax * P, ay * P, 0), B(bx * P, by * P, 0);
    const Vec3 t = (B - A).normalized(), left = Vec3::UnitZ().cross(t);
    for (int side = 0; side < 2; ++side) {
      Side sd;
      sd.n = (side == 0 ? 1.0 : -1.0) * left;
      sd.t = t;
      sd.origin = A + hw * t + hw * sd.n;
      sd.length = P - 2 * hw;
      if (rng.chance(cfg.building_probability))
        b.building_row(sd);
      else
        b.fence(sd);
      if (rng.chance(0.6)) b.trees(sd);
      b.poles(sd);
      b.cars(sd);
    }
    x0 = std::min({x0, A.x(), B.x()});
    x1 = std::max({x1, A.x(), B.x()});
    y0 = std::min({y0, A.y(), B.y()});
    y1 = std::max({y1, A.y(), B.y()});
  }
  const double margin = 0.5 * P;
  b.ground_mesh(x0 - margin, y0 - margin, x1 + margin, y1 + margin);
}

}  // namespace

OutdoorScene generate_outdoor_scene(const OutdoorSceneConfig& cfg, double route_length, std::uint64_t seed) {
  cfg.validate();
  if (!(route_length > 0 && route_length < 1e5)) throw InputError("route length must be in (0, 100 km)");
  Rng rng(seed);
  OutdoorScene sc;
  sc.pitch = rng.uniform(cfg.min_block, cfg.max_block);
  sc.road_width = cfg.road_width;
  draw_terrain(sc, rng, cfg.slope);
  const StreetEdges edges = plan_route(sc, rng, cfg.turn_probability, route_length);
  furnish_streets(sc, rng, cfg, edges);
  sc.counts["street_segments"] = static_cast<int>(edges.size());
  sc.geometry.build();
  sc.reflectance.resize(sc.geometry.size(), 0.3f);
  return sc;
}

}  // namespace spherenet::synth
