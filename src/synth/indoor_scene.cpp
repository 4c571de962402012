// Indoor scene generator. Everything is assembled from a few primitives (bevelled boxes, frusta, ellipsoids,
// meshes); variety of local shape matters more than looks, since the descriptor learns from local geometry.
#include <spherenet/synth/indoor_scene.hpp>
#include <spherenet/synth/mesh.hpp>
#include <spherenet/types.hpp>

#include "synth_rng.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace spherenet::synth {

void IndoorSceneConfig::validate() const {
  if (min_rooms < 1 || max_rooms < min_rooms || max_rooms > 12)
    throw InputError("rooms: need 1 <= min_rooms <= max_rooms <= 12");
  if (!(min_room_side >= 1.5) || !(max_room_side >= min_room_side) || max_room_side > 30)
    throw InputError("room sides: need 1.5 <= min_room_side <= max_room_side <= 30 m");
  if (!(min_height >= 2.0) || !(max_height >= min_height) || max_height > 10)
    throw InputError("ceiling height: need 2 <= min_height <= max_height <= 10 m");
  if (!(wall_thickness > 0.01 && wall_thickness < 1.0)) throw InputError("wall_thickness must be in (0.01, 1) m");
  for (double p : {wide_opening_probability, window_probability, mesh_probability})
    if (!(p >= 0 && p <= 1)) throw InputError("probabilities must be in [0, 1]");
  if (!(furniture_coverage >= 0 && furniture_coverage <= 0.6)) throw InputError("furniture_coverage must be in [0, 0.6]");
  if (!(clutter_density >= 0 && clutter_density <= 100)) throw InputError("clutter_density must be in [0, 100]");
  if (!(mesh_min_size > 0) || !(mesh_max_size >= mesh_min_size)) throw InputError("need 0 < mesh_min_size <= mesh_max_size");
  if (!(max_bevel >= 0 && max_bevel < 0.2)) throw InputError("max_bevel must be in [0, 0.2) m");
}

MeshLibrary load_mesh_library(const std::vector<std::string>& paths) {
  MeshLibrary lib;
  for (const auto& p : paths) {
    TriangleMesh m = load_mesh(p);
    normalize_mesh(m);
    auto shape = std::make_shared<const MeshShape>(m);
    lib.total_triangles += shape->triangles();
    lib.meshes.push_back(std::move(shape));
    lib.names.push_back(m.name);
  }
  return lib;
}

bool FloorPlan::free(double x, double y, double wall_margin, double obstacle_margin) const {
  bool inside = false;
  for (const auto& r : rooms) inside = inside || r.contains(x, y, wall_margin);
  if (!inside) return false;
  for (const auto& o : obstacles)
    if (x > o.x0 - obstacle_margin && x < o.x1 + obstacle_margin && y > o.y0 - obstacle_margin && y < o.y1 + obstacle_margin)
      return false;
  return true;
}

namespace {

using V3 = Eigen::Vector3f;

Eigen::Matrix3f rot_z(double a) { return Eigen::AngleAxisf(static_cast<float>(a), V3::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3f rot_x(double a) { return Eigen::AngleAxisf(static_cast<float>(a), V3::UnitX()).toRotationMatrix(); }
Eigen::Matrix3f rot_y(double a) { return Eigen::AngleAxisf(static_cast<float>(a), V3::UnitY()).toRotationMatrix(); }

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
  Frame f;              ///< origin at the centre of the surface top
  double hx = 0, hy = 0;
  double clearance = 0.4;  ///< free height above it
  bool shelf = false;      ///< bookshelf board: rows of books instead of scattered items
};

class Builder {
 public:
  Builder(Geometry& g, Rng& rng, const IndoorSceneConfig& cfg, const MeshLibrary& lib,
          std::map<std::string, int>& counts)
      : g_(g), rng_(rng), cfg_(cfg), lib_(lib), counts_(counts) {}

  Rng& rng() { return rng_; }
  void count(const std::string& what) { ++counts_[what]; }
  double bevel() { return rng_.chance(0.3) ? 0.0 : rng_.uniform(0.002, std::max(0.002, cfg_.max_bevel)); }

  void box(const Frame& f, const V3& c, const V3& half, double bevel = 0, double dyaw = 0) {
    Placement p;
    p.R = f.R() * rot_z(dyaw);
    p.t = f.to_world(c);
    g_.add_box(p, half, static_cast<float>(bevel));
  }
  /// Frustum along local z (axis 2), or lying along x (axis 0) / y (axis 1).
  void frustum(const Frame& f, const V3& c, double r0, double r1, double half_h, int axis = 2) {
    Placement p;
    p.R = f.R() * (axis == 0 ? rot_y(M_PI / 2) : axis == 1 ? rot_x(M_PI / 2) : Eigen::Matrix3f::Identity());
    p.t = f.to_world(c);
    g_.add_frustum(p, static_cast<float>(r0), static_cast<float>(r1), static_cast<float>(half_h));
  }
  void ellipsoid(const Frame& f, const V3& c, const V3& radii, double dyaw = 0) {
    Placement p;
    p.R = f.R() * rot_z(dyaw);
    p.t = f.to_world(c);
    p.scale = radii;
    g_.add_ellipsoid(p);
  }
  /// A real mesh standing on the frame's z = 0 plane at `c`; largest side = size; returns its footprint radius
  /// and height via out params. Orientation: one of the six axis-aligned "up" choices, then a random yaw, so the
  /// bottom is exactly at the surface.
  bool mesh(const Frame& f, const V3& c, double size, double& radius, double& height) {
    if (lib_.meshes.empty()) return false;
    const int k = rng_.integer(0, static_cast<int>(lib_.meshes.size()) - 1);
    const auto& m = lib_.meshes[k];
    static const double ups[6][2] = {{0, 0}, {M_PI, 0}, {M_PI / 2, 0}, {-M_PI / 2, 0}, {0, M_PI / 2}, {0, -M_PI / 2}};
    const int u = rng_.integer(0, 5);
    const Eigen::Matrix3f Rl = rot_z(rng_.uniform(0, 2 * M_PI)) * rot_x(ups[u][0]) * rot_y(ups[u][1]);
    Aabb rb;  // bounds of the rotated, scaled mesh box (exact for axis-aligned "up" choices)
    for (int q = 0; q < 8; ++q) {
      const Aabb& b = m->bounds();
      const V3 corner((q & 1) ? b.hi.x() : b.lo.x(), (q & 2) ? b.hi.y() : b.lo.y(), (q & 4) ? b.hi.z() : b.lo.z());
      rb.extend(Rl * corner * static_cast<float>(size));
    }
    Placement p;
    p.R = f.R() * Rl;
    const V3 lift(-rb.center().x(), -rb.center().y(), -rb.lo.z());
    p.t = f.to_world(c + lift);
    p.scale = V3::Constant(static_cast<float>(size));
    g_.add_mesh(p, m);
    radius = 0.5 * std::max(rb.hi.x() - rb.lo.x(), rb.hi.y() - rb.lo.y());
    height = rb.hi.z() - rb.lo.z();
    ++counts_["mesh:" + lib_.names[k]];
    count("meshes");
    return true;
  }

  std::vector<Surface> surfaces;

  // ---------------------------------------------------------------- furniture (footprint W x D, front +y)
  void table(const Frame& f, double W, double D) {
    const double H = rng_.uniform(0.70, 0.78), th = rng_.uniform(0.025, 0.05);
    box(f, V3(0, 0, H - th / 2), V3(W / 2, D / 2, th / 2), bevel());
    const double inset = rng_.uniform(0.03, 0.08);
    const bool round_legs = rng_.chance(0.5);
    const double lw = rng_.uniform(0.02, 0.035);
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2) {
        const V3 c(sx * (W / 2 - inset - lw), sy * (D / 2 - inset - lw), (H - th) / 2);
        if (round_legs) frustum(f, c, lw, lw * rng_.uniform(0.8, 1.2), (H - th) / 2);
        else box(f, c, V3(lw, lw, (H - th) / 2));
      }
    if (rng_.chance(0.5))  // apron
      for (int sy = -1; sy <= 1; sy += 2) box(f, V3(0, sy * (D / 2 - inset - lw), H - th - 0.05), V3(W / 2 - inset - 2 * lw, 0.01, 0.05));
    surfaces.push_back({f.child(V3(0, 0, H), 0), W / 2 - 0.02, D / 2 - 0.02, 0.5, false});
    count("table");
  }
  void round_table(const Frame& f, double W) {
    const double H = rng_.uniform(0.70, 0.76), r = W / 2, th = 0.03;
    frustum(f, V3(0, 0, H - th / 2), r, r, th / 2);
    frustum(f, V3(0, 0, (H - th) / 2), 0.04, 0.05, (H - th) / 2);
    frustum(f, V3(0, 0, 0.015), r * 0.5, r * 0.45, 0.015);
    surfaces.push_back({f.child(V3(0, 0, H), 0), r * 0.68, r * 0.68, 0.5, false});
    count("round_table");
  }
  void chair(const Frame& f) {
    const double s = rng_.uniform(0.4, 0.5), H = rng_.uniform(0.42, 0.48), lw = rng_.uniform(0.015, 0.025);
    box(f, V3(0, 0, H - 0.02), V3(s / 2, s / 2, 0.02), bevel());
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2) box(f, V3(sx * (s / 2 - lw), sy * (s / 2 - lw), (H - 0.04) / 2), V3(lw, lw, (H - 0.04) / 2));
    const double bh = rng_.uniform(0.35, 0.5);
    if (rng_.chance(0.5)) {
      box(f, V3(0, -s / 2 + 0.02, H + bh / 2), V3(s / 2, 0.02, bh / 2), bevel());
    } else {  // slatted back
      for (int sx = -1; sx <= 1; sx += 2) box(f, V3(sx * (s / 2 - lw), -s / 2 + lw, H + bh / 2), V3(lw, lw, bh / 2));
      const int n = rng_.integer(2, 4);
      for (int k = 0; k < n; ++k) box(f, V3(0, -s / 2 + lw, H + bh * (k + 1) / (n + 1)), V3(s / 2 - lw, 0.012, 0.03));
    }
    count("chair");
  }
  void shelf(const Frame& f, double W, double D, double ceiling) {
    const double H = std::min(ceiling - 0.2, rng_.uniform(0.9, 2.1)), t = rng_.uniform(0.015, 0.03);
    for (int sx = -1; sx <= 1; sx += 2) box(f, V3(sx * (W / 2 - t / 2), 0, H / 2), V3(t / 2, D / 2, H / 2));
    if (rng_.chance(0.8)) box(f, V3(0, -D / 2 + 0.005, H / 2), V3(W / 2 - t, 0.005, H / 2));
    const int n = std::max(2, static_cast<int>(H / rng_.uniform(0.3, 0.42)));
    for (int k = 0; k <= n; ++k) {
      const double z = 0.06 + (H - 0.06 - t) * k / n;
      box(f, V3(0, 0, z + t / 2), V3(W / 2 - t, D / 2, t / 2));
      if (k < n)
        surfaces.push_back({f.child(V3(0, 0, z + t), 0), W / 2 - t - 0.005, D / 2 - 0.01,
                            (H - 0.06) / n - t - 0.02, rng_.chance(0.6)});
    }
    surfaces.back().clearance = 0.35;  // the top board
    count("shelf");
  }
  void cabinet(const Frame& f, double W, double D, double H) {
    const double plinth = rng_.chance(0.6) ? 0.08 : 0.0;
    if (plinth > 0) box(f, V3(0, -0.03, plinth / 2), V3(W / 2 - 0.03, D / 2 - 0.05, plinth / 2));
    else for (int sx = -1; sx <= 1; sx += 2) for (int sy = -1; sy <= 1; sy += 2)
      frustum(f, V3(sx * (W / 2 - 0.05), sy * (D / 2 - 0.05), 0.03), 0.02, 0.02, 0.03);
    const double z0 = plinth > 0 ? plinth : 0.06;
    box(f, V3(0, 0, z0 + (H - z0) / 2), V3(W / 2, D / 2 - 0.01, (H - z0) / 2), bevel());
    // fronts: doors or drawers, slightly proud, with handles
    const int cols = std::max(1, static_cast<int>(W / rng_.uniform(0.35, 0.6)));
    const int rows = rng_.chance(0.5) ? 1 : rng_.integer(2, 4);
    const double fw = W / cols, fh = (H - z0) / rows;
    const bool knob = rng_.chance(0.5);
    for (int c = 0; c < cols; ++c)
      for (int r = 0; r < rows; ++r) {
        const V3 fc(-W / 2 + fw * (c + 0.5), D / 2 - 0.005, z0 + fh * (r + 0.5));
        box(f, fc, V3(fw / 2 - 0.004, 0.008, fh / 2 - 0.004));
        const V3 hc = fc + V3(rows > 1 ? 0.0 : (c % 2 ? -1 : 1) * (fw / 2 - 0.06), 0.03, rows > 1 ? 0.0 : fh * 0.3);
        if (knob) ellipsoid(f, hc, V3(0.015, 0.02, 0.015));
        else frustum(f, hc, 0.007, 0.007, rows > 1 ? 0.06 : 0.05, rows > 1 ? 0 : 2);
      }
    surfaces.push_back({f.child(V3(0, 0, H), 0), W / 2 - 0.02, D / 2 - 0.03, 0.5, false});
    count("cabinet");
  }
  void sofa(const Frame& f, double W, double D) {
    const double seat = rng_.uniform(0.38, 0.46), base = rng_.uniform(0.12, 0.25), arm = rng_.uniform(0.12, 0.25);
    const double bev = rng_.uniform(0.02, 0.05);
    for (int sx = -1; sx <= 1; sx += 2) for (int sy = -1; sy <= 1; sy += 2)
      frustum(f, V3(sx * (W / 2 - 0.08), sy * (D / 2 - 0.08), 0.04), 0.025, 0.02, 0.04);
    box(f, V3(0, 0, 0.08 + base / 2), V3(W / 2, D / 2, base / 2), bev);
    const int n = rng_.integer(1, 3);
    const double cw = (W - 2 * arm) / n;
    for (int k = 0; k < n; ++k) {
      box(f, V3(-W / 2 + arm + cw * (k + 0.5), 0.05, (0.08 + base + seat) / 2), V3(cw / 2 - 0.005, D / 2 - 0.12, (seat - 0.08 - base) / 2 + 0.02), bev);
      box(f, V3(-W / 2 + arm + cw * (k + 0.5), -D / 2 + 0.12, seat + 0.22), V3(cw / 2 - 0.005, 0.08, 0.2), bev);
    }
    box(f, V3(0, -D / 2 + 0.04, (0.08 + seat + 0.45) / 2), V3(W / 2, 0.04, (seat + 0.45 - 0.08) / 2), bev);
    for (int sx = -1; sx <= 1; sx += 2) box(f, V3(sx * (W / 2 - arm / 2), 0, (0.08 + seat + 0.2) / 2), V3(arm / 2, D / 2, (seat + 0.2 - 0.08) / 2), bev);
    if (rng_.chance(0.6)) ellipsoid(f, V3(-W / 2 + arm + 0.2, -D / 2 + 0.3, seat + 0.2), V3(0.2, 0.08, 0.18), rng_.uniform(-0.4, 0.4));
    count("sofa");
  }
  void bed(const Frame& f, double W, double D) {  // W = width, D = length (headboard at -y)
    const double fh = rng_.uniform(0.2, 0.35), mh = rng_.uniform(0.15, 0.25);
    box(f, V3(0, 0, fh / 2), V3(W / 2, D / 2, fh / 2), bevel());
    box(f, V3(0, 0.02, fh + mh / 2), V3(W / 2 - 0.03, D / 2 - 0.04, mh / 2), rng_.uniform(0.03, 0.06));
    box(f, V3(0, -D / 2 + 0.03, rng_.uniform(0.45, 0.6)), V3(W / 2, 0.03, 0.25), bevel());
    const int pillows = W > 1.3 ? 2 : 1;
    for (int k = 0; k < pillows; ++k)
      ellipsoid(f, V3(-W / 2 + W * (k + 0.5) / pillows, -D / 2 + 0.3, fh + mh + 0.06), V3(W / pillows * 0.38, 0.2, 0.07), rng_.uniform(-0.2, 0.2));
    if (rng_.chance(0.6)) box(f, V3(0, D * 0.15, fh + mh + 0.02), V3(W / 2 + 0.02, D * 0.3, 0.025), 0.02);  // blanket
    count("bed");
  }
  void boxes(const Frame& f, double W, double D) {
    double z = 0;
    const int n = rng_.integer(1, 3);
    for (int k = 0; k < n && z < 1.5; ++k) {
      const double h = rng_.uniform(0.15, 0.5), s = 1.0 - 0.2 * k;
      box(f, V3(rng_.uniform(-0.03, 0.03), rng_.uniform(-0.03, 0.03), z + h / 2), V3(W / 2 * s, D / 2 * s, h / 2),
          rng_.uniform(0, 0.01), rng_.uniform(-0.3, 0.3));
      z += h;
    }
    surfaces.push_back({f.child(V3(0, 0, z), 0), W / 2 * 0.7, D / 2 * 0.7, 0.4, false});
    count("boxes");
  }
  void round_thing(const Frame& f, double W, double ceiling) {
    const int kind = rng_.integer(0, 3);
    const double r = W / 2;
    if (kind == 0) {  // bin / barrel
      const double h = rng_.uniform(0.3, 0.9);
      frustum(f, V3(0, 0, h / 2), r * rng_.uniform(0.75, 1.0), r, h / 2);
      count("bin");
    } else if (kind == 1) {  // plant: pot + foliage
      const double h = rng_.uniform(0.25, 0.5);
      frustum(f, V3(0, 0, h / 2), r * 0.7, r, h / 2);
      const int n = rng_.integer(1, 4);
      for (int k = 0; k < n; ++k)
        ellipsoid(f, V3(rng_.uniform(-r, r) * 0.5, rng_.uniform(-r, r) * 0.5, h + rng_.uniform(0.1, 0.4)),
                  V3(r * rng_.uniform(0.6, 1.2), r * rng_.uniform(0.6, 1.2), r * rng_.uniform(0.6, 1.5)), rng_.uniform(0, 3));
      count("plant");
    } else if (kind == 2) {  // floor lamp
      const double h = rng_.uniform(1.2, std::min(1.8, ceiling - 0.3));
      frustum(f, V3(0, 0, 0.015), r * 0.8, r * 0.75, 0.015);
      frustum(f, V3(0, 0, h / 2), 0.012, 0.012, h / 2);
      frustum(f, V3(0, 0, h), r, r * 0.6, rng_.uniform(0.1, 0.18));
      count("lamp");
    } else {  // column / pillar, square or round
      if (rng_.chance(0.5)) frustum(f, V3(0, 0, ceiling / 2), r, r, ceiling / 2);
      else box(f, V3(0, 0, ceiling / 2), V3(r, r, ceiling / 2), bevel());
      count("column");
    }
  }
  void pedestal_mesh(const Frame& f, double W) {
    const double h = rng_.uniform(0.3, 1.0);
    box(f, V3(0, 0, h / 2), V3(W / 2, W / 2, h / 2), bevel());
    double rad, hh;
    if (!mesh(f.child(V3(0, 0, h), 0), V3::Zero(), rng_.uniform(0.3, 0.7), rad, hh))
      ellipsoid(f, V3(0, 0, h + W * 0.35), V3::Constant(static_cast<float>(W * 0.35)));
    count("pedestal");
  }
  void desk(const Frame& f, double W, double D) {
    table(f, W, D);
    surfaces.pop_back();
    const double H = 0.74;
    const Frame top = f.child(V3(0, 0, H), 0);
    const double mw = rng_.uniform(0.4, 0.65), mh = mw * rng_.uniform(0.55, 0.65);
    frustum(top, V3(0, -D / 4, 0.01), 0.1, 0.09, 0.01);
    box(top, V3(0, -D / 4, 0.12), V3(0.02, 0.015, 0.12));
    box(top, V3(0, -D / 4 + 0.03, 0.12 + mh / 2), V3(mw / 2, 0.015, mh / 2), 0.004, rng_.uniform(-0.2, 0.2));
    box(top, V3(rng_.uniform(-0.1, 0.1), D / 4, 0.012), V3(0.22, 0.07, 0.012), 0.003, rng_.uniform(-0.2, 0.2));
    box(f, V3(W / 2 - 0.15, 0, 0.22), V3(0.09, 0.22, 0.22), 0.005);  // tower under the desk
    surfaces.push_back({top.child(V3(0, 0, 0), 0), W / 2 - 0.05, D / 2 - 0.05, 0.4, false});
    count("desk");
  }

  // ---------------------------------------------------------------- clutter
  void clutter(const Surface& s, double density) {
    if (s.shelf) return books(s);
    const int n = static_cast<int>(std::round(density * 4 * s.hx * s.hy * rng_.uniform(0.3, 1.3)));
    std::vector<Eigen::Vector3d> placed;  // x, y, radius
    for (int k = 0, tries = 0; k < n && tries < 8 * n + 8; ++tries) {
      double r = rng_.uniform(0.03, 0.14);
      const double x = rng_.uniform(-s.hx + r, s.hx - r), y = rng_.uniform(-s.hy + r, s.hy - r);
      if (s.hx < r || s.hy < r) continue;
      bool clash = false;
      for (const auto& p : placed) clash = clash || std::hypot(p.x() - x, p.y() - y) < p.z() + r;
      if (clash) continue;
      const V3 c(static_cast<float>(x), static_cast<float>(y), 0);
      const double hmax = std::max(0.03, s.clearance);
      const double u = rng_.uniform();
      if (u < cfg_.mesh_probability && !lib_.meshes.empty()) {
        double rad, hh;
        const double size = std::min(rng_.uniform(cfg_.mesh_min_size, cfg_.mesh_max_size), std::max(0.05, hmax));
        mesh(s.f, c, size, rad, hh);
        r = std::max(r, rad);
      } else {
        const int kind = rng_.integer(0, 5);
        const double h = std::min(hmax, rng_.uniform(0.03, 0.3));
        if (kind == 0) box(s.f, c + V3(0, 0, h / 2), V3(r * 0.7, r * rng_.uniform(0.3, 0.7), h / 2), rng_.uniform(0, 0.01), rng_.uniform(0, M_PI));
        else if (kind == 1) frustum(s.f, c + V3(0, 0, h / 2), r * 0.5, r * rng_.uniform(0.4, 0.6), h / 2);  // cup / can
        else if (kind == 2) {  // bottle
          const double hb = std::min(hmax, rng_.uniform(0.15, 0.32)), rb = rng_.uniform(0.025, 0.045);
          frustum(s.f, c + V3(0, 0, hb * 0.35), rb, rb, hb * 0.35);
          frustum(s.f, c + V3(0, 0, hb * 0.8), rb, rb * 0.35, hb * 0.1);
          frustum(s.f, c + V3(0, 0, hb * 0.95), rb * 0.35, rb * 0.35, hb * 0.05);
          r = rb;
        } else if (kind == 3) {  // ball / fruit
          const double rr = std::min(r, hmax / 2) * 0.8;
          ellipsoid(s.f, c + V3(0, 0, rr), V3(rr, rr, rr * rng_.uniform(0.85, 1.1)));
        } else if (kind == 4) {  // bowl
          frustum(s.f, c + V3(0, 0, std::min(hmax, 0.06) / 2), r * 0.5, r, std::min(hmax, 0.06) / 2);
        } else {  // stack of books lying flat
          double z = 0;
          const int m = rng_.integer(1, 4);
          for (int q = 0; q < m; ++q) {
            const double th = rng_.uniform(0.015, 0.05);
            if (z + th > hmax) break;
            box(s.f, c + V3(0, 0, z + th / 2), V3(r * 0.8, r * 0.6, th / 2), 0.002, rng_.uniform(-0.3, 0.3));
            z += th;
          }
        }
      }
      placed.emplace_back(x, y, r);
      ++k;
      count("clutter");
    }
  }
  void books(const Surface& s) {
    double x = -s.hx + rng_.uniform(0, 0.1);
    while (x < s.hx - 0.02) {
      if (rng_.chance(0.12)) { x += rng_.uniform(0.05, 0.3); continue; }  // gap
      const double w = rng_.uniform(0.015, 0.06);
      if (x + w > s.hx) break;
      const double h = std::min(s.clearance, rng_.uniform(0.14, 0.32)), d = std::min(2 * s.hy, rng_.uniform(0.12, 0.26));
      if (h < 0.05) break;
      box(s.f, V3(static_cast<float>(x + w / 2), static_cast<float>(-s.hy + d / 2), static_cast<float>(h / 2)), V3(w / 2, d / 2, h / 2), 0.002);
      x += w + rng_.uniform(0, 0.004);
      count("book");
    }
  }

 private:
  Geometry& g_;
  Rng& rng_;
  const IndoorSceneConfig& cfg_;
  const MeshLibrary& lib_;
  std::map<std::string, int>& counts_;
};

struct WallLine {
  int axis;     // 0: line x = c (varies in y); 1: line y = c (varies in x)
  double c;
  std::vector<std::pair<double, double>> spans;  // per room edge
  std::vector<int> span_room;
  struct Opening { double u0, u1, z0, z1; };
  std::vector<Opening> openings;
};

}  // namespace

IndoorScene generate_indoor_scene(const IndoorSceneConfig& cfg, const MeshLibrary& lib, std::uint64_t seed) {
  cfg.validate();
  Rng rng(mix_seed(seed, 0x5ce7e));
  IndoorScene scene;
  FloorPlan& plan = scene.plan;
  const double t = cfg.wall_thickness;
  const double H = rng.uniform(cfg.min_height, cfg.max_height);
  plan.ceiling = H;

  // ---- room layout: attach each new rectangle to a side of an existing one, sharing >= 1.2 m of wall
  const int n_rooms = rng.integer(cfg.min_rooms, cfg.max_rooms);
  auto side = [&] { return rng.uniform(cfg.min_room_side, cfg.max_room_side); };
  plan.rooms.push_back({0, 0, side(), side()});
  struct Link { int a, b, axis; double c, u0, u1; };
  std::vector<Link> links;
  for (int tries = 0; static_cast<int>(plan.rooms.size()) < n_rooms && tries < 200; ++tries) {
    const int a = rng.integer(0, static_cast<int>(plan.rooms.size()) - 1);
    const Rect2 ra = plan.rooms[a];
    const double w = side(), d = side();
    const int s = rng.integer(0, 3);
    Rect2 r;
    if (s < 2) {  // +x / -x neighbour
      const double off = rng.uniform(ra.y0 - d + 1.2, ra.y1 - 1.2);
      r = s == 0 ? Rect2{ra.x1 + t, off, ra.x1 + t + w, off + d} : Rect2{ra.x0 - t - w, off, ra.x0 - t, off + d};
    } else {
      const double off = rng.uniform(ra.x0 - w + 1.2, ra.x1 - 1.2);
      r = s == 2 ? Rect2{off, ra.y1 + t, off + w, ra.y1 + t + d} : Rect2{off, ra.y0 - t - d, off + w, ra.y0 - t};
    }
    bool clash = false;
    for (const auto& o : plan.rooms) clash = clash || r.overlaps(o, -1e-6);
    if (clash) continue;
    const int b = static_cast<int>(plan.rooms.size());
    plan.rooms.push_back(r);
    if (s < 2) links.push_back({a, b, 0, s == 0 ? ra.x1 + t / 2 : ra.x0 - t / 2, std::max(ra.y0, r.y0), std::min(ra.y1, r.y1)});
    else links.push_back({a, b, 1, s == 2 ? ra.y1 + t / 2 : ra.y0 - t / 2, std::max(ra.x0, r.x0), std::min(ra.x1, r.x1)});
  }

  // ---- walls: room edges sit on wall centre lines half a thickness outside the interior
  std::vector<WallLine> lines;
  auto line_for = [&](int axis, double c) -> WallLine& {
    for (auto& l : lines) if (l.axis == axis && std::fabs(l.c - c) < 1e-6) return l;
    lines.push_back(WallLine{axis, c, {}, {}, {}});
    return lines.back();
  };
  for (int i = 0; i < static_cast<int>(plan.rooms.size()); ++i) {
    const Rect2& r = plan.rooms[i];
    for (double c : {r.x0 - t / 2, r.x1 + t / 2}) { auto& l = line_for(0, c); l.spans.push_back({r.y0 - t, r.y1 + t}); l.span_room.push_back(i); }
    for (double c : {r.y0 - t / 2, r.y1 + t / 2}) { auto& l = line_for(1, c); l.spans.push_back({r.x0 - t, r.x1 + t}); l.span_room.push_back(i); }
  }
  for (const auto& k : links) {
    auto& l = line_for(k.axis, k.c);
    const double len = k.u1 - k.u0;
    FloorPlan::Door door;
    door.room_a = k.a;
    door.room_b = k.b;
    {
      const Rect2& ra = plan.rooms[k.a];
      const Rect2& rb = plan.rooms[k.b];
      const double dc = k.axis == 0 ? (rb.x0 + rb.x1) - (ra.x0 + ra.x1) : (rb.y0 + rb.y1) - (ra.y0 + ra.y1);
      door.normal = k.axis == 0 ? Eigen::Vector2d(dc > 0 ? 1 : -1, 0) : Eigen::Vector2d(0, dc > 0 ? 1 : -1);
    }
    if (rng.chance(cfg.wide_opening_probability) && len > 1.5) {
      const double w = len * rng.uniform(0.5, 0.9), u = rng.uniform(k.u0 + 0.05, k.u1 - w - 0.05);
      l.openings.push_back({u, u + w, 0.0, H - rng.uniform(0.0, 0.3)});
      door.center = k.axis == 0 ? Eigen::Vector2d(k.c, u + w / 2) : Eigen::Vector2d(u + w / 2, k.c);
    } else {
      const double w = rng.uniform(0.8, std::min(1.4, len - 0.2)), u = rng.uniform(k.u0 + 0.1, k.u1 - w - 0.1);
      l.openings.push_back({u, u + w, 0.0, std::min(H - 0.1, rng.uniform(2.0, 2.2))});
      door.center = k.axis == 0 ? Eigen::Vector2d(k.c, u + w / 2) : Eigen::Vector2d(u + w / 2, k.c);
    }
    plan.doors.push_back(door);
  }
  // windows on walls that belong to one room only
  for (auto& l : lines) {
    if (l.spans.size() != 1 || !rng.chance(cfg.window_probability)) continue;
    const double a = l.spans[0].first + 0.4, b = l.spans[0].second - 0.4;
    const int n = rng.integer(1, 2);
    const double seg = (b - a) / n;
    for (int k = 0; k < n; ++k) {
      const double w = std::min(seg - 0.2, rng.uniform(0.6, 1.6));
      if (w < 0.4) continue;
      const double u = a + seg * k + rng.uniform(0.1, seg - w - 0.1 + 1e-9);
      const double z0 = rng.uniform(0.7, 1.0), z1 = std::min(H - 0.15, z0 + rng.uniform(0.9, 1.5));
      l.openings.push_back({u, u + w, z0, z1});
    }
  }
  Builder B(scene.geometry, rng, cfg, lib, scene.counts);
  const Frame world;
  for (auto& l : lines) {
    // union of spans, then cut the openings out
    auto spans = l.spans;
    std::sort(spans.begin(), spans.end());
    std::vector<std::pair<double, double>> merged;
    for (const auto& s : spans) {
      if (!merged.empty() && s.first <= merged.back().second + 1e-9) merged.back().second = std::max(merged.back().second, s.second);
      else merged.push_back(s);
    }
    std::sort(l.openings.begin(), l.openings.end(), [](const auto& p, const auto& q) { return p.u0 < q.u0; });
    auto wall_box = [&](double u0, double u1, double z0, double z1) {
      if (u1 - u0 < 1e-3 || z1 - z0 < 1e-3) return;
      const double u = (u0 + u1) / 2, hu = (u1 - u0) / 2;
      const V3 c = l.axis == 0 ? V3(l.c, u, (z0 + z1) / 2) : V3(u, l.c, (z0 + z1) / 2);
      const V3 half = l.axis == 0 ? V3(t / 2, hu, (z1 - z0) / 2) : V3(hu, t / 2, (z1 - z0) / 2);
      B.box(world, c, half);
    };
    for (const auto& m : merged) {
      double u = m.first;
      for (const auto& o : l.openings) {
        if (o.u1 <= m.first || o.u0 >= m.second) continue;
        wall_box(u, o.u0, 0, H);
        wall_box(o.u0, o.u1, 0, o.z0);
        wall_box(o.u0, o.u1, o.z1, H);
        if (o.z0 > 0.1) {  // window sill
          const V3 c = l.axis == 0 ? V3(l.c, (o.u0 + o.u1) / 2, o.z0 - 0.02) : V3((o.u0 + o.u1) / 2, l.c, o.z0 - 0.02);
          const V3 half = l.axis == 0 ? V3(t / 2 + 0.04, (o.u1 - o.u0) / 2 + 0.05, 0.02) : V3((o.u1 - o.u0) / 2 + 0.05, t / 2 + 0.04, 0.02);
          B.box(world, c, half, 0.005);
          B.count("window");
        } else if (o.z1 < 2.4 && o.u1 - o.u0 < 1.5) {  // door frame
          for (double uu : {o.u0, o.u1}) {
            const V3 c = l.axis == 0 ? V3(l.c, uu, o.z1 / 2) : V3(uu, l.c, o.z1 / 2);
            const V3 half = l.axis == 0 ? V3(t / 2 + 0.015, 0.04, o.z1 / 2) : V3(0.04, t / 2 + 0.015, o.z1 / 2);
            B.box(world, c, half, 0.003);
          }
          B.count("door");
        }
        u = o.u1;
      }
      wall_box(u, m.second, 0, H);
    }
  }
  // floor, ceiling, skirting, wall decorations, ceiling lamps
  for (int i = 0; i < static_cast<int>(plan.rooms.size()); ++i) {
    const Rect2& r = plan.rooms[i];
    const V3 c((r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, 0);
    const V3 half((r.x1 - r.x0) / 2 + t, (r.y1 - r.y0) / 2 + t, 0.05);
    B.box(world, c - V3(0, 0, 0.05), half);
    B.box(world, c + V3(0, 0, H + 0.05), half);
    if (rng.chance(0.6)) {  // skirting boards (they run under doors too; a 1 cm step is harmless)
      const double sh = rng.uniform(0.05, 0.1), st = 0.012;
      B.box(world, V3(c.x(), r.y0 + st / 2, sh / 2), V3(half.x() - t, st / 2, sh / 2));
      B.box(world, V3(c.x(), r.y1 - st / 2, sh / 2), V3(half.x() - t, st / 2, sh / 2));
      B.box(world, V3(r.x0 + st / 2, c.y(), sh / 2), V3(st / 2, half.y() - t, sh / 2));
      B.box(world, V3(r.x1 - st / 2, c.y(), sh / 2), V3(st / 2, half.y() - t, sh / 2));
    }
    const int lamps = rng.integer(0, 2);
    for (int k = 0; k < lamps; ++k) {
      const V3 p(rng.uniform(r.x0 + 0.5, r.x1 - 0.5), rng.uniform(r.y0 + 0.5, r.y1 - 0.5), H);
      if (rng.chance(0.5)) B.frustum(world, p - V3(0, 0, 0.05), 0.2, 0.2, 0.05);
      else { B.frustum(world, p - V3(0, 0, 0.3), 0.006, 0.006, 0.3); B.frustum(world, p - V3(0, 0, 0.7), 0.25, 0.08, 0.12); }
      B.count("ceiling_lamp");
    }
    const int pictures = rng.integer(0, 4);
    for (int k = 0; k < pictures; ++k) {  // thin frames on the walls (may sit over an opening: then they hang in it)
      const int s = rng.integer(0, 3);
      const double w = rng.uniform(0.3, 1.0), h = rng.uniform(0.25, 0.8), z = rng.uniform(1.2, std::min(H - 0.3, 1.9));
      const double d = rng.uniform(0.01, 0.04);
      if (s < 2) {
        const double x = s == 0 ? r.x0 + d / 2 : r.x1 - d / 2;
        if (r.y1 - r.y0 < w + 0.4) continue;
        B.box(world, V3(x, rng.uniform(r.y0 + w / 2 + 0.2, r.y1 - w / 2 - 0.2), z), V3(d / 2, w / 2, h / 2), 0.004);
      } else {
        const double y = s == 2 ? r.y0 + d / 2 : r.y1 - d / 2;
        if (r.x1 - r.x0 < w + 0.4) continue;
        B.box(world, V3(rng.uniform(r.x0 + w / 2 + 0.2, r.x1 - w / 2 - 0.2), y, z), V3(w / 2, d / 2, h / 2), 0.004);
      }
      B.count("picture");
    }
  }

  // ---- furniture
  std::vector<Rect2> keep_free;  // in front of / behind every door
  for (const auto& d : plan.doors) keep_free.push_back({d.center.x() - 0.9, d.center.y() - 0.9, d.center.x() + 0.9, d.center.y() + 0.9});
  for (int i = 0; i < static_cast<int>(plan.rooms.size()); ++i) {
    const Rect2& room = plan.rooms[i];
    double covered = 0;
    const double target = cfg.furniture_coverage * room.area();
    for (int attempt = 0; attempt < 80 && covered < target; ++attempt) {
      // type and footprint
      const double u = rng.uniform();
      int type;
      double W, D;
      if (u < 0.14) { type = 0; W = rng.uniform(0.8, 1.8); D = rng.uniform(0.6, 1.0); }         // table
      else if (u < 0.20) { type = 1; W = rng.uniform(0.7, 1.2); D = W; }                         // round table
      else if (u < 0.32) { type = 2; W = rng.uniform(0.6, 1.2); D = rng.uniform(0.28, 0.42); }  // shelf
      else if (u < 0.46) { type = 3; W = rng.uniform(0.45, 1.6); D = rng.uniform(0.4, 0.62); }  // cabinet
      else if (u < 0.54) { type = 4; W = rng.uniform(1.4, 2.3); D = rng.uniform(0.8, 0.98); }   // sofa
      else if (u < 0.60) { type = 5; W = rng.uniform(0.9, 1.8); D = rng.uniform(1.9, 2.1); }    // bed
      else if (u < 0.70) { type = 6; W = rng.uniform(0.25, 0.7); D = rng.uniform(0.25, 0.7); } // boxes
      else if (u < 0.80) { type = 7; W = rng.uniform(0.2, 0.55); D = W; }                        // round things
      else if (u < 0.86) { type = 8; W = rng.uniform(0.3, 0.6); D = W; }                         // mesh on pedestal
      else if (u < 0.94) { type = 9; W = rng.uniform(1.0, 1.6); D = rng.uniform(0.6, 0.8); }    // desk
      else { type = 10; W = rng.uniform(0.4, 0.5); D = W; }                                      // lone chair
      // placement: against a wall (facing into the room) or free-standing
      const bool wall_type = type == 2 || type == 3 || type == 4 || type == 5 || type == 9;
      Frame f;
      if (wall_type || rng.chance(0.35)) {
        const int s = rng.integer(0, 3);
        const double gap = rng.uniform(0.0, 0.03);
        if (s == 0) { f.yaw = 0; f.origin = V3(rng.uniform(room.x0 + W / 2, room.x1 - W / 2), room.y0 + D / 2 + gap, 0); }
        else if (s == 1) { f.yaw = M_PI; f.origin = V3(rng.uniform(room.x0 + W / 2, room.x1 - W / 2), room.y1 - D / 2 - gap, 0); }
        else if (s == 2) { f.yaw = -M_PI / 2; f.origin = V3(room.x0 + D / 2 + gap, rng.uniform(room.y0 + W / 2, room.y1 - W / 2), 0); }
        else { f.yaw = M_PI / 2; f.origin = V3(room.x1 - D / 2 - gap, rng.uniform(room.y0 + W / 2, room.y1 - W / 2), 0); }
      } else {
        f.yaw = rng.chance(0.5) ? rng.integer(0, 3) * M_PI / 2 : rng.uniform(0, 2 * M_PI);
        f.origin = V3(rng.uniform(room.x0 + 0.3, room.x1 - 0.3), rng.uniform(room.y0 + 0.3, room.y1 - 0.3), 0);
      }
      const double c = std::fabs(std::cos(f.yaw)), s = std::fabs(std::sin(f.yaw));
      const double ex = c * W / 2 + s * D / 2, ey = s * W / 2 + c * D / 2;
      const double pad = (type == 0 || type == 1) ? 0.45 : 0.0;  // room for chairs
      Rect2 fp{f.origin.x() - ex, f.origin.y() - ey, f.origin.x() + ex, f.origin.y() + ey};
      if (fp.x0 < room.x0 - 1e-6 || fp.y0 < room.y0 - 1e-6 || fp.x1 > room.x1 + 1e-6 || fp.y1 > room.y1 + 1e-6) continue;
      bool clash = false;
      const Rect2 padded{fp.x0 - pad, fp.y0 - pad, fp.x1 + pad, fp.y1 + pad};
      for (const auto& o : plan.obstacles) clash = clash || padded.overlaps(o, 0.05);
      for (const auto& o : keep_free) clash = clash || fp.overlaps(o);
      if (clash) continue;
      switch (type) {
        case 0: B.table(f, W, D); break;
        case 1: B.round_table(f, W); break;
        case 2: B.shelf(f, W, D, H); break;
        case 3: B.cabinet(f, W, D, rng.uniform(0.5, 1.1)); break;
        case 4: B.sofa(f, W, D); break;
        case 5: B.bed(f, W, D); break;
        case 6: B.boxes(f, W, D); break;
        case 7: B.round_thing(f, W, H); break;
        case 8: B.pedestal_mesh(f, W); break;
        case 9: B.desk(f, W, D); break;
        default: B.chair(f); break;
      }
      plan.obstacles.push_back(fp);
      covered += fp.area();
      if (type == 0 || type == 1 || type == 9) {  // chairs around tables
        const int n = type == 9 ? 1 : rng.integer(0, 4);
        for (int k = 0; k < n; ++k) {
          const int side_k = type == 9 ? 0 : k;
          const double dist = (side_k % 2 == 0 ? D : W) / 2 + rng.uniform(0.1, 0.3);
          const double ang = side_k * M_PI / 2 + M_PI / 2;  // 0: in front (+y), 1: -x, ...
          const V3 off(static_cast<float>(dist * std::cos(ang)), static_cast<float>(dist * std::sin(ang)), 0);
          const Frame cf = f.child(off, ang + M_PI / 2 + rng.uniform(-0.3, 0.3));
          const Rect2 cfp{cf.origin.x() - 0.3, cf.origin.y() - 0.3, cf.origin.x() + 0.3, cf.origin.y() + 0.3};
          if (!room.contains(cf.origin.x(), cf.origin.y(), 0.3)) continue;
          bool cc = false;
          for (const auto& o : keep_free) cc = cc || cfp.overlaps(o);
          if (cc) continue;
          B.chair(cf);
          plan.obstacles.push_back(cfp);
        }
      }
    }
    // a few meshes or boxes standing on the floor
    const int floor_items = rng.integer(0, 3);
    for (int k = 0; k < floor_items; ++k) {
      const double x = rng.uniform(room.x0 + 0.3, room.x1 - 0.3), y = rng.uniform(room.y0 + 0.3, room.y1 - 0.3);
      if (!plan.free(x, y, 0.0, 0.3)) continue;
      bool cc = false;
      for (const auto& o : keep_free) cc = cc || o.contains(x, y);
      if (cc) continue;
      double rad = 0.2, hh;
      if (!B.mesh(world, V3(x, y, 0), rng.uniform(0.25, 0.6), rad, hh)) B.ellipsoid(world, V3(x, y, 0.15), V3(0.15, 0.15, 0.15));
      plan.obstacles.push_back({x - rad, y - rad, x + rad, y + rad});
      B.count("floor_object");
    }
  }
  for (const auto& s : B.surfaces) B.clutter(s, cfg.clutter_density);
  scene.geometry.build();
  scene.counts["shapes"] = static_cast<int>(scene.geometry.size());
  scene.counts["rooms"] = static_cast<int>(plan.rooms.size());
  return scene;
}

}  // namespace spherenet::synth
