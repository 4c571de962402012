// SPDX-License-Identifier: BSD-3-Clause
// Indoor scene generator: room layout, walls with doors and windows, room finishings, furniture placement and
// clutter, one step after another on one random stream (so the order of the steps and of their draws is part
// of the output). The furniture itself is built in indoor_furniture.cpp.
#include <spherenet/synth/indoor_scene.hpp>
#include <spherenet/synth/mesh.hpp>
#include <spherenet/types.hpp>
#include <spherenet/util/random.hpp>

#include "indoor_furniture.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iterator>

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
  if (!(furniture_coverage >= 0 && furniture_coverage <= 0.6))
    throw InputError("furniture_coverage must be in [0, 0.6]");
  if (!(clutter_density >= 0 && clutter_density <= 100)) throw InputError("clutter_density must be in [0, 100]");
  if (!(mesh_min_size > 0) || !(mesh_max_size >= mesh_min_size))
    throw InputError("need 0 < mesh_min_size <= mesh_max_size");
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
    if (x > o.x0 - obstacle_margin && x < o.x1 + obstacle_margin && y > o.y0 - obstacle_margin &&
        y < o.y1 + obstacle_margin)
      return false;
  return true;
}

namespace {

using indoor::Builder;
using indoor::Frame;
using indoor::Furniture;
using indoor::V3;

// ---------------------------------------------------------------- room layout

/// Two rooms sharing the wall line `c` on `axis` (0: x = c, 1: y = c) over [u0, u1] along it.
struct Link {
  int a, b, axis;
  double c, u0, u1;
};

/// A room of w x d attached to side `side` (0: +x, 1: -x, 2: +y, 3: -y) of `ra`, a wall thickness t away,
/// sharing at least 1.2 m of wall with it.
Rect2 attached_room(const Rect2& ra, int side, double w, double d, double t, Rng& rng) {
  if (side < 2) {
    const double off = rng.uniform(ra.y0 - d + 1.2, ra.y1 - 1.2);
    return side == 0 ? Rect2{ra.x1 + t, off, ra.x1 + t + w, off + d} : Rect2{ra.x0 - t - w, off, ra.x0 - t, off + d};
  }
  const double off = rng.uniform(ra.x0 - w + 1.2, ra.x1 - 1.2);
  return side == 2 ? Rect2{off, ra.y1 + t, off + w, ra.y1 + t + d} : Rect2{off, ra.y0 - t - d, off + w, ra.y0 - t};
}

/// The shared wall of room a (ra) and room b (r), attached on `side` of ra.
Link shared_wall(int a, int b, const Rect2& ra, const Rect2& r, int side, double t) {
  if (side < 2)
    return {a, b, 0, side == 0 ? ra.x1 + t / 2 : ra.x0 - t / 2, std::max(ra.y0, r.y0), std::min(ra.y1, r.y1)};
  return {a, b, 1, side == 2 ? ra.y1 + t / 2 : ra.y0 - t / 2, std::max(ra.x0, r.x0), std::min(ra.x1, r.x1)};
}

bool overlaps_any(const Rect2& r, const std::vector<Rect2>& rooms) {
  bool clash = false;
  for (const auto& o : rooms) clash = clash || r.overlaps(o, -1e-6);
  return clash;
}

/// Attaches each new rectangle to a side of an existing one (so every room is reachable); returns the links.
std::vector<Link> lay_out_rooms(const IndoorSceneConfig& cfg, Rng& rng, std::vector<Rect2>& rooms) {
  const double t = cfg.wall_thickness;
  const int n_rooms = rng.integer(cfg.min_rooms, cfg.max_rooms);
  auto side = [&] { return rng.uniform(cfg.min_room_side, cfg.max_room_side); };
  rooms.push_back({0, 0, side(), side()});
  std::vector<Link> links;
  for (int tries = 0; static_cast<int>(rooms.size()) < n_rooms && tries < 200; ++tries) {
    const int a = rng.integer(0, static_cast<int>(rooms.size()) - 1);
    const Rect2 ra = rooms[a];
    const double w = side(), d = side();
    const int s = rng.integer(0, 3);
    const Rect2 r = attached_room(ra, s, w, d, t, rng);
    if (overlaps_any(r, rooms)) continue;
    const int b = static_cast<int>(rooms.size());
    rooms.push_back(r);
    links.push_back(shared_wall(a, b, ra, r, s, t));
  }
  return links;
}

// ---------------------------------------------------------------- walls

/// One wall centre line: the room edges on it and the openings (doors, gaps, windows) cut into it.
struct WallLine {
  int axis;  // 0: line x = c (varies in y); 1: line y = c (varies in x)
  double c;
  std::vector<std::pair<double, double>> spans;  // per room edge
  struct Opening {
    double u0, u1, z0, z1;
  };
  std::vector<Opening> openings;
};

WallLine& line_for(std::vector<WallLine>& lines, int axis, double c) {
  for (auto& l : lines)
    if (l.axis == axis && std::fabs(l.c - c) < 1e-6) return l;
  lines.push_back(WallLine{axis, c, {}, {}});
  return lines.back();
}

/// Room edges sit on wall centre lines half a thickness outside the interior; rooms side by side share a line.
std::vector<WallLine> wall_lines(const std::vector<Rect2>& rooms, double t) {
  std::vector<WallLine> lines;
  for (const Rect2& r : rooms) {
    for (double c : {r.x0 - t / 2, r.x1 + t / 2}) line_for(lines, 0, c).spans.push_back({r.y0 - t, r.y1 + t});
    for (double c : {r.y0 - t / 2, r.y1 + t / 2}) line_for(lines, 1, c).spans.push_back({r.x0 - t, r.x1 + t});
  }
  return lines;
}

Eigen::Vector2d point_on_line(int axis, double c, double u) {
  return axis == 0 ? Eigen::Vector2d(c, u) : Eigen::Vector2d(u, c);
}

/// Unit normal of the shared wall on `axis`, pointing from room a into room b.
Eigen::Vector2d across_wall(const Rect2& ra, const Rect2& rb, int axis) {
  const double dc = axis == 0 ? (rb.x0 + rb.x1) - (ra.x0 + ra.x1) : (rb.y0 + rb.y1) - (ra.y0 + ra.y1);
  return axis == 0 ? Eigen::Vector2d(dc > 0 ? 1 : -1, 0) : Eigen::Vector2d(0, dc > 0 ? 1 : -1);
}

/// Cuts the connection of a link into its wall: a wide open-plan gap or a door. Returns it for the plan.
FloorPlan::Door connect(const Link& k, const FloorPlan& plan, const IndoorSceneConfig& cfg, Rng& rng, WallLine& line) {
  const double H = plan.ceiling, len = k.u1 - k.u0;
  FloorPlan::Door door;
  door.room_a = k.a;
  door.room_b = k.b;
  door.normal = across_wall(plan.rooms[k.a], plan.rooms[k.b], k.axis);
  if (rng.chance(cfg.wide_opening_probability) && len > 1.5) {
    const double w = len * rng.uniform(0.5, 0.9), u = rng.uniform(k.u0 + 0.05, k.u1 - w - 0.05);
    line.openings.push_back({u, u + w, 0.0, H - rng.uniform(0.0, 0.3)});
    door.center = point_on_line(k.axis, k.c, u + w / 2);
  } else {
    const double w = rng.uniform(0.8, std::min(1.4, len - 0.2)), u = rng.uniform(k.u0 + 0.1, k.u1 - w - 0.1);
    line.openings.push_back({u, u + w, 0.0, std::min(H - 0.1, rng.uniform(2.0, 2.2))});
    door.center = point_on_line(k.axis, k.c, u + w / 2);
  }
  return door;
}

/// One or two windows, only on walls that belong to one room (exterior walls: nothing behind them).
void add_windows(WallLine& l, const IndoorSceneConfig& cfg, Rng& rng, double H) {
  if (l.spans.size() != 1 || !rng.chance(cfg.window_probability)) return;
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

/// The union of the room edges on a line (a shared wall is one wall).
std::vector<std::pair<double, double>> merged_spans(std::vector<std::pair<double, double>> spans) {
  std::sort(spans.begin(), spans.end());
  std::vector<std::pair<double, double>> merged;
  for (const auto& s : spans) {
    if (!merged.empty() && s.first <= merged.back().second + 1e-9)
      merged.back().second = std::max(merged.back().second, s.second);
    else
      merged.push_back(s);
  }
  return merged;
}

/// A piece of wall along the line from u0 to u1, from height z0 to z1 (nothing if degenerate).
void wall_piece(Builder& B, const WallLine& l, double t, double u0, double u1, double z0, double z1) {
  if (u1 - u0 < 1e-3 || z1 - z0 < 1e-3) return;
  const double u = (u0 + u1) / 2, hu = (u1 - u0) / 2;
  const V3 c = l.axis == 0 ? V3(l.c, u, (z0 + z1) / 2) : V3(u, l.c, (z0 + z1) / 2);
  const V3 half = l.axis == 0 ? V3(t / 2, hu, (z1 - z0) / 2) : V3(hu, t / 2, (z1 - z0) / 2);
  B.box(Frame(), c, half);
}

void window_sill(Builder& B, const WallLine& l, double t, const WallLine::Opening& o) {
  const V3 c = l.axis == 0 ? V3(l.c, (o.u0 + o.u1) / 2, o.z0 - 0.02) : V3((o.u0 + o.u1) / 2, l.c, o.z0 - 0.02);
  const V3 half =
      l.axis == 0 ? V3(t / 2 + 0.04, (o.u1 - o.u0) / 2 + 0.05, 0.02) : V3((o.u1 - o.u0) / 2 + 0.05, t / 2 + 0.04, 0.02);
  B.box(Frame(), c, half, 0.005);
  B.count("window");
}

void door_frame(Builder& B, const WallLine& l, double t, const WallLine::Opening& o) {
  for (double uu : {o.u0, o.u1}) {
    const V3 c = l.axis == 0 ? V3(l.c, uu, o.z1 / 2) : V3(uu, l.c, o.z1 / 2);
    const V3 half = l.axis == 0 ? V3(t / 2 + 0.015, 0.04, o.z1 / 2) : V3(0.04, t / 2 + 0.015, o.z1 / 2);
    B.box(Frame(), c, half, 0.003);
  }
  B.count("door");
}

/// The wall boxes of one line: its merged spans with the openings cut out, sills under windows and frames
/// around doors (not around wide gaps).
void build_wall(Builder& B, WallLine& l, double t, double H) {
  const auto merged = merged_spans(l.spans);
  std::sort(l.openings.begin(), l.openings.end(), [](const auto& p, const auto& q) { return p.u0 < q.u0; });
  for (const auto& m : merged) {
    double u = m.first;
    for (const auto& o : l.openings) {
      if (o.u1 <= m.first || o.u0 >= m.second) continue;
      wall_piece(B, l, t, u, o.u0, 0, H);
      wall_piece(B, l, t, o.u0, o.u1, 0, o.z0);
      wall_piece(B, l, t, o.u0, o.u1, o.z1, H);
      if (o.z0 > 0.1)
        window_sill(B, l, t, o);
      else if (o.z1 < 2.4 && o.u1 - o.u0 < 1.5)
        door_frame(B, l, t, o);
      u = o.u1;
    }
    wall_piece(B, l, t, u, m.second, 0, H);
  }
}

// ---------------------------------------------------------------- room finishings

V3 room_center(const Rect2& r) { return V3((r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, 0); }
/// Half extents of the floor and ceiling slabs: the room plus the walls around it.
V3 slab_half(const Rect2& r, double t) { return V3((r.x1 - r.x0) / 2 + t, (r.y1 - r.y0) / 2 + t, 0.05); }

void floor_and_ceiling(Builder& B, const Rect2& r, double t, double H) {
  const V3 c = room_center(r), half = slab_half(r, t);
  B.box(Frame(), c - V3(0, 0, 0.05), half);
  B.box(Frame(), c + V3(0, 0, H + 0.05), half);
}

/// Skirting boards in 60 % of the rooms (they run under doors too; a 1 cm step is harmless).
void skirting_boards(Builder& B, Rng& rng, const Rect2& r, double t) {
  if (!rng.chance(0.6)) return;
  const V3 c = room_center(r), half = slab_half(r, t);
  const double sh = rng.uniform(0.05, 0.1), st = 0.012;
  B.box(Frame(), V3(c.x(), r.y0 + st / 2, sh / 2), V3(half.x() - t, st / 2, sh / 2));
  B.box(Frame(), V3(c.x(), r.y1 - st / 2, sh / 2), V3(half.x() - t, st / 2, sh / 2));
  B.box(Frame(), V3(r.x0 + st / 2, c.y(), sh / 2), V3(st / 2, half.y() - t, sh / 2));
  B.box(Frame(), V3(r.x1 - st / 2, c.y(), sh / 2), V3(st / 2, half.y() - t, sh / 2));
}

/// 0-2 lamps: flat discs on the ceiling or shades hanging on a cord.
void ceiling_lamps(Builder& B, Rng& rng, const Rect2& r, double H) {
  const int lamps = rng.integer(0, 2);
  for (int k = 0; k < lamps; ++k) {
    const V3 p(rng.uniform(r.x0 + 0.5, r.x1 - 0.5), rng.uniform(r.y0 + 0.5, r.y1 - 0.5), H);
    if (rng.chance(0.5))
      B.frustum(Frame(), p - V3(0, 0, 0.05), 0.2, 0.2, 0.05);
    else {
      B.frustum(Frame(), p - V3(0, 0, 0.3), 0.006, 0.006, 0.3);
      B.frustum(Frame(), p - V3(0, 0, 0.7), 0.25, 0.08, 0.12);
    }
    B.count("ceiling_lamp");
  }
}

/// 0-4 thin frames on the walls (one may sit over an opening: then it hangs in it).
void pictures(Builder& B, Rng& rng, const Rect2& r, double H) {
  const int n = rng.integer(0, 4);
  for (int k = 0; k < n; ++k) {
    const int s = rng.integer(0, 3);
    const double w = rng.uniform(0.3, 1.0), h = rng.uniform(0.25, 0.8), z = rng.uniform(1.2, std::min(H - 0.3, 1.9));
    const double d = rng.uniform(0.01, 0.04);
    if (s < 2) {
      const double x = s == 0 ? r.x0 + d / 2 : r.x1 - d / 2;
      if (r.y1 - r.y0 < w + 0.4) continue;
      B.box(Frame(), V3(x, rng.uniform(r.y0 + w / 2 + 0.2, r.y1 - w / 2 - 0.2), z), V3(d / 2, w / 2, h / 2), 0.004);
    } else {
      const double y = s == 2 ? r.y0 + d / 2 : r.y1 - d / 2;
      if (r.x1 - r.x0 < w + 0.4) continue;
      B.box(Frame(), V3(rng.uniform(r.x0 + w / 2 + 0.2, r.x1 - w / 2 - 0.2), y, z), V3(w / 2, d / 2, h / 2), 0.004);
    }
    B.count("picture");
  }
}

void finish_room(Builder& B, Rng& rng, const Rect2& r, double t, double H) {
  floor_and_ceiling(B, r, t, H);
  skirting_boards(B, rng, r, t);
  ceiling_lamps(B, rng, r, H);
  pictures(B, rng, r, H);
}

// ---------------------------------------------------------------- furniture placement

/// A furniture kind with its share of the draws and its footprint range (W x D, m; square: D = W).
struct FurnitureShare {
  double cumulative;  // draw u in [0, 1): the first entry with u < cumulative
  Furniture kind;
  double w0, w1, d0, d1;
  bool square;
};
constexpr FurnitureShare kFurnitureShares[] = {
    {0.14, Furniture::table, 0.8, 1.8, 0.6, 1.0, false},    {0.20, Furniture::round_table, 0.7, 1.2, 0, 0, true},
    {0.32, Furniture::shelf, 0.6, 1.2, 0.28, 0.42, false},  {0.46, Furniture::cabinet, 0.45, 1.6, 0.4, 0.62, false},
    {0.54, Furniture::sofa, 1.4, 2.3, 0.8, 0.98, false},    {0.60, Furniture::bed, 0.9, 1.8, 1.9, 2.1, false},
    {0.70, Furniture::boxes, 0.25, 0.7, 0.25, 0.7, false},  {0.80, Furniture::round_thing, 0.2, 0.55, 0, 0, true},
    {0.86, Furniture::pedestal_mesh, 0.3, 0.6, 0, 0, true}, {0.94, Furniture::desk, 1.0, 1.6, 0.6, 0.8, false},
    {1.00, Furniture::chair, 0.4, 0.5, 0, 0, true},  // a lone chair
};

struct FurnitureDraw {
  Furniture kind;
  double W, D;
};

FurnitureDraw draw_furniture(Rng& rng) {
  const double u = rng.uniform();
  const FurnitureShare* s = std::begin(kFurnitureShares);
  while (u >= s->cumulative && s + 1 != std::end(kFurnitureShares)) ++s;
  const double W = rng.uniform(s->w0, s->w1);
  const double D = s->square ? W : rng.uniform(s->d0, s->d1);
  return {s->kind, W, D};
}

bool stands_against_wall(Furniture k) {
  return k == Furniture::shelf || k == Furniture::cabinet || k == Furniture::sofa || k == Furniture::bed ||
         k == Furniture::desk;
}
bool gets_chairs(Furniture k) { return k == Furniture::table || k == Furniture::round_table || k == Furniture::desk; }

/// Against a random wall, facing into the room.
Frame against_wall(double W, double D, const Rect2& room, Rng& rng) {
  Frame f;
  const int s = rng.integer(0, 3);
  const double gap = rng.uniform(0.0, 0.03);
  if (s == 0) {
    f.yaw = 0;
    f.origin = V3(rng.uniform(room.x0 + W / 2, room.x1 - W / 2), room.y0 + D / 2 + gap, 0);
  } else if (s == 1) {
    f.yaw = M_PI;
    f.origin = V3(rng.uniform(room.x0 + W / 2, room.x1 - W / 2), room.y1 - D / 2 - gap, 0);
  } else if (s == 2) {
    f.yaw = -M_PI / 2;
    f.origin = V3(room.x0 + D / 2 + gap, rng.uniform(room.y0 + W / 2, room.y1 - W / 2), 0);
  } else {
    f.yaw = M_PI / 2;
    f.origin = V3(room.x1 - D / 2 - gap, rng.uniform(room.y0 + W / 2, room.y1 - W / 2), 0);
  }
  return f;
}

/// Anywhere in the room, half of the time axis-aligned.
Frame free_standing(const Rect2& room, Rng& rng) {
  Frame f;
  f.yaw = rng.chance(0.5) ? rng.integer(0, 3) * M_PI / 2 : rng.uniform(0, 2 * M_PI);
  f.origin = V3(rng.uniform(room.x0 + 0.3, room.x1 - 0.3), rng.uniform(room.y0 + 0.3, room.y1 - 0.3), 0);
  return f;
}

/// Axis-aligned bounds of a W x D footprint at frame f.
Rect2 footprint(const Frame& f, double W, double D) {
  const double c = std::fabs(std::cos(f.yaw)), s = std::fabs(std::sin(f.yaw));
  const double ex = c * W / 2 + s * D / 2, ey = s * W / 2 + c * D / 2;
  return {f.origin.x() - ex, f.origin.y() - ey, f.origin.x() + ex, f.origin.y() + ey};
}

bool inside_room(const Rect2& fp, const Rect2& room) {
  return !(fp.x0 < room.x0 - 1e-6 || fp.y0 < room.y0 - 1e-6 || fp.x1 > room.x1 + 1e-6 || fp.y1 > room.y1 + 1e-6);
}

bool overlaps_any_of(const Rect2& r, const std::vector<Rect2>& others, double margin = 0) {
  bool clash = false;
  for (const auto& o : others) clash = clash || r.overlaps(o, margin);
  return clash;
}

/// Whether footprint fp is free: `pad` around it (room for chairs) stays 5 cm off other furniture, and it
/// keeps clear of the door areas.
bool footprint_free(const Rect2& fp, double pad, const FloorPlan& plan, const std::vector<Rect2>& keep_free) {
  const Rect2 padded{fp.x0 - pad, fp.y0 - pad, fp.x1 + pad, fp.y1 + pad};
  const bool clash = overlaps_any_of(padded, plan.obstacles, 0.05);
  return !(clash || overlaps_any_of(fp, keep_free));
}

/// 0-4 chairs around a table (one per side, front first), one in front of a desk.
void chairs_around(Builder& B, Rng& rng, const FurnitureDraw& t, const Frame& f, const Rect2& room,
                   const std::vector<Rect2>& keep_free, FloorPlan& plan) {
  const bool desk = t.kind == Furniture::desk;
  const int n = desk ? 1 : rng.integer(0, 4);
  for (int k = 0; k < n; ++k) {
    const int side_k = desk ? 0 : k;
    const double dist = (side_k % 2 == 0 ? t.D : t.W) / 2 + rng.uniform(0.1, 0.3);
    const double ang = side_k * M_PI / 2 + M_PI / 2;  // 0: in front (+y), 1: -x, ...
    const V3 off(static_cast<float>(dist * std::cos(ang)), static_cast<float>(dist * std::sin(ang)), 0);
    const Frame cf = f.child(off, ang + M_PI / 2 + rng.uniform(-0.3, 0.3));
    const Rect2 cfp{cf.origin.x() - 0.3, cf.origin.y() - 0.3, cf.origin.x() + 0.3, cf.origin.y() + 0.3};
    if (!room.contains(cf.origin.x(), cf.origin.y(), 0.3)) continue;
    if (overlaps_any_of(cfp, keep_free)) continue;
    B.chair(cf);
    plan.obstacles.push_back(cfp);
  }
}

/// Draws furniture until it covers the configured share of the floor (or 80 attempts are used up).
void furnish_room(Builder& B, Rng& rng, const IndoorSceneConfig& cfg, const Rect2& room,
                  const std::vector<Rect2>& keep_free, FloorPlan& plan) {
  double covered = 0;
  const double target = cfg.furniture_coverage * room.area();
  for (int attempt = 0; attempt < 80 && covered < target; ++attempt) {
    const FurnitureDraw d = draw_furniture(rng);
    const Frame f =
        stands_against_wall(d.kind) || rng.chance(0.35) ? against_wall(d.W, d.D, room, rng) : free_standing(room, rng);
    const Rect2 fp = footprint(f, d.W, d.D);
    const double pad =
        (d.kind == Furniture::table || d.kind == Furniture::round_table) ? 0.45 : 0.0;  // room for chairs
    if (!inside_room(fp, room) || !footprint_free(fp, pad, plan, keep_free)) continue;
    B.furniture(d.kind, f, d.W, d.D, plan.ceiling);
    plan.obstacles.push_back(fp);
    covered += fp.area();
    if (gets_chairs(d.kind)) chairs_around(B, rng, d, f, room, keep_free, plan);
  }
}

/// 0-3 meshes (or balls when there are none) standing on free floor, not in front of a door.
void place_floor_items(Builder& B, Rng& rng, const Rect2& room, const std::vector<Rect2>& keep_free, FloorPlan& plan) {
  const int floor_items = rng.integer(0, 3);
  for (int k = 0; k < floor_items; ++k) {
    const double x = rng.uniform(room.x0 + 0.3, room.x1 - 0.3), y = rng.uniform(room.y0 + 0.3, room.y1 - 0.3);
    if (!plan.free(x, y, 0.0, 0.3)) continue;
    bool cc = false;
    for (const auto& o : keep_free) cc = cc || o.contains(x, y);
    if (cc) continue;
    double rad = 0.2, hh;
    if (!B.mesh(Frame(), V3(x, y, 0), rng.uniform(0.25, 0.6), rad, hh))
      B.ellipsoid(Frame(), V3(x, y, 0.15), V3(0.15, 0.15, 0.15));
    plan.obstacles.push_back({x - rad, y - rad, x + rad, y + rad});
    B.count("floor_object");
  }
}

/// The floor in front of and behind every door stays free, so the trajectory can pass.
std::vector<Rect2> door_areas(const std::vector<FloorPlan::Door>& doors) {
  std::vector<Rect2> areas;
  for (const auto& d : doors)
    areas.push_back({d.center.x() - 0.9, d.center.y() - 0.9, d.center.x() + 0.9, d.center.y() + 0.9});
  return areas;
}

}  // namespace

IndoorScene generate_indoor_scene(const IndoorSceneConfig& cfg, const MeshLibrary& lib, std::uint64_t seed) {
  cfg.validate();
  Rng rng(mix_seed(seed, 0x5ce7e));
  IndoorScene scene;
  FloorPlan& plan = scene.plan;
  const double t = cfg.wall_thickness;
  plan.ceiling = rng.uniform(cfg.min_height, cfg.max_height);
  const std::vector<Link> links = lay_out_rooms(cfg, rng, plan.rooms);
  std::vector<WallLine> lines = wall_lines(plan.rooms, t);
  for (const auto& k : links) {
    WallLine& line = line_for(lines, k.axis, k.c);
    plan.doors.push_back(connect(k, plan, cfg, rng, line));
  }
  for (auto& l : lines) add_windows(l, cfg, rng, plan.ceiling);

  Builder B(scene.geometry, rng, cfg, lib, scene.counts);
  for (auto& l : lines) build_wall(B, l, t, plan.ceiling);
  for (const Rect2& room : plan.rooms) finish_room(B, rng, room, t, plan.ceiling);
  const std::vector<Rect2> keep_free = door_areas(plan.doors);
  for (const Rect2& room : plan.rooms) {
    furnish_room(B, rng, cfg, room, keep_free, plan);
    place_floor_items(B, rng, room, keep_free, plan);
  }
  for (const auto& s : B.surfaces) B.clutter(s, cfg.clutter_density);

  scene.geometry.build();
  scene.counts["shapes"] = static_cast<int>(scene.geometry.size());
  scene.counts["rooms"] = static_cast<int>(plan.rooms.size());
  return scene;
}

}  // namespace spherenet::synth
