// SPDX-License-Identifier: BSD-3-Clause
// Furniture and clutter of the indoor scenes. The order of the random draws is part of the output: a change
// here changes the generated scenes for every seed.
#include "indoor_furniture.hpp"

#include <algorithm>
#include <cmath>

namespace spherenet::synth::indoor {

double Builder::bevel() { return rng_.chance(0.3) ? 0.0 : rng_.uniform(0.002, std::max(0.002, cfg_.max_bevel)); }

// ---------------------------------------------------------------- primitives

void Builder::box(const Frame& f, const V3& c, const V3& half, double bevel, double dyaw) {
  Placement p;
  p.R = f.R() * rot_z(dyaw);
  p.t = f.to_world(c);
  g_.add_box(p, half, static_cast<float>(bevel));
}

void Builder::frustum(const Frame& f, const V3& c, double r0, double r1, double half_h, int axis) {
  Placement p;
  p.R = f.R() * (axis == 0 ? rot_y(M_PI / 2) : axis == 1 ? rot_x(M_PI / 2) : Eigen::Matrix3f::Identity());
  p.t = f.to_world(c);
  g_.add_frustum(p, static_cast<float>(r0), static_cast<float>(r1), static_cast<float>(half_h));
}

void Builder::ellipsoid(const Frame& f, const V3& c, const V3& radii, double dyaw) {
  Placement p;
  p.R = f.R() * rot_z(dyaw);
  p.t = f.to_world(c);
  p.scale = radii;
  g_.add_ellipsoid(p);
}

bool Builder::mesh(const Frame& f, const V3& c, double size, double& radius, double& height) {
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

// ---------------------------------------------------------------- furniture (footprint W x D, front +y)

void Builder::furniture(Furniture kind, const Frame& f, double W, double D, double ceiling) {
  switch (kind) {
    case Furniture::table: table(f, W, D); break;
    case Furniture::round_table: round_table(f, W); break;
    case Furniture::shelf: shelf(f, W, D, ceiling); break;
    case Furniture::cabinet: cabinet(f, W, D, rng_.uniform(0.5, 1.1)); break;
    case Furniture::sofa: sofa(f, W, D); break;
    case Furniture::bed: bed(f, W, D); break;
    case Furniture::boxes: boxes(f, W, D); break;
    case Furniture::round_thing: round_thing(f, W, ceiling); break;
    case Furniture::pedestal_mesh: pedestal_mesh(f, W); break;
    case Furniture::desk: desk(f, W, D); break;
    case Furniture::chair: chair(f); break;
  }
}

double Builder::table(const Frame& f, double W, double D) {
  const double H = rng_.uniform(0.70, 0.78), th = rng_.uniform(0.025, 0.05);
  box(f, V3(0, 0, H - th / 2), V3(W / 2, D / 2, th / 2), bevel());
  const double inset = rng_.uniform(0.03, 0.08);
  const bool round_legs = rng_.chance(0.5);
  const double lw = rng_.uniform(0.02, 0.035);
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2) {
      const V3 c(sx * (W / 2 - inset - lw), sy * (D / 2 - inset - lw), (H - th) / 2);
      if (round_legs)
        frustum(f, c, lw, lw * rng_.uniform(0.8, 1.2), (H - th) / 2);
      else
        box(f, c, V3(lw, lw, (H - th) / 2));
    }
  if (rng_.chance(0.5))  // apron
    for (int sy = -1; sy <= 1; sy += 2)
      box(f, V3(0, sy * (D / 2 - inset - lw), H - th - 0.05), V3(W / 2 - inset - 2 * lw, 0.01, 0.05));
  surfaces.push_back({f.child(V3(0, 0, H), 0), W / 2 - 0.02, D / 2 - 0.02, 0.5, false});
  count("table");
  return H;
}

void Builder::round_table(const Frame& f, double W) {
  const double H = rng_.uniform(0.70, 0.76), r = W / 2, th = 0.03;
  frustum(f, V3(0, 0, H - th / 2), r, r, th / 2);
  frustum(f, V3(0, 0, (H - th) / 2), 0.04, 0.05, (H - th) / 2);
  frustum(f, V3(0, 0, 0.015), r * 0.5, r * 0.45, 0.015);
  surfaces.push_back({f.child(V3(0, 0, H), 0), r * 0.68, r * 0.68, 0.5, false});
  count("round_table");
}

void Builder::chair(const Frame& f) {
  const double s = rng_.uniform(0.4, 0.5), H = rng_.uniform(0.42, 0.48), lw = rng_.uniform(0.015, 0.025);
  box(f, V3(0, 0, H - 0.02), V3(s / 2, s / 2, 0.02), bevel());
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2)
      box(f, V3(sx * (s / 2 - lw), sy * (s / 2 - lw), (H - 0.04) / 2), V3(lw, lw, (H - 0.04) / 2));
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

void Builder::shelf(const Frame& f, double W, double D, double ceiling) {
  const double H = std::min(ceiling - 0.2, rng_.uniform(0.9, 2.1)), t = rng_.uniform(0.015, 0.03);
  for (int sx = -1; sx <= 1; sx += 2) box(f, V3(sx * (W / 2 - t / 2), 0, H / 2), V3(t / 2, D / 2, H / 2));
  if (rng_.chance(0.8)) box(f, V3(0, -D / 2 + 0.005, H / 2), V3(W / 2 - t, 0.005, H / 2));
  const int n = std::max(2, static_cast<int>(H / rng_.uniform(0.3, 0.42)));
  for (int k = 0; k <= n; ++k) {
    const double z = 0.06 + (H - 0.06 - t) * k / n;
    box(f, V3(0, 0, z + t / 2), V3(W / 2 - t, D / 2, t / 2));
    if (k < n)
      surfaces.push_back(
          {f.child(V3(0, 0, z + t), 0), W / 2 - t - 0.005, D / 2 - 0.01, (H - 0.06) / n - t - 0.02, rng_.chance(0.6)});
  }
  surfaces.back().clearance = 0.35;  // the top board
  count("shelf");
}

void Builder::cabinet(const Frame& f, double W, double D, double H) {
  const double plinth = rng_.chance(0.6) ? 0.08 : 0.0;
  if (plinth > 0)
    box(f, V3(0, -0.03, plinth / 2), V3(W / 2 - 0.03, D / 2 - 0.05, plinth / 2));
  else
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2)
        frustum(f, V3(sx * (W / 2 - 0.05), sy * (D / 2 - 0.05), 0.03), 0.02, 0.02, 0.03);
  const double z0 = plinth > 0 ? plinth : 0.06;
  box(f, V3(0, 0, z0 + (H - z0) / 2), V3(W / 2, D / 2 - 0.01, (H - z0) / 2), bevel());
  cabinet_fronts(f, W, D, H, z0);
  surfaces.push_back({f.child(V3(0, 0, H), 0), W / 2 - 0.02, D / 2 - 0.03, 0.5, false});
  count("cabinet");
}

// Doors or drawers, slightly proud of the body, with knobs or bar handles.
void Builder::cabinet_fronts(const Frame& f, double W, double D, double H, double z0) {
  const int cols = std::max(1, static_cast<int>(W / rng_.uniform(0.35, 0.6)));
  const int rows = rng_.chance(0.5) ? 1 : rng_.integer(2, 4);
  const double fw = W / cols, fh = (H - z0) / rows;
  const bool knob = rng_.chance(0.5);
  for (int c = 0; c < cols; ++c)
    for (int r = 0; r < rows; ++r) {
      const V3 fc(-W / 2 + fw * (c + 0.5), D / 2 - 0.005, z0 + fh * (r + 0.5));
      box(f, fc, V3(fw / 2 - 0.004, 0.008, fh / 2 - 0.004));
      const V3 hc = fc + V3(rows > 1 ? 0.0 : (c % 2 ? -1 : 1) * (fw / 2 - 0.06), 0.03, rows > 1 ? 0.0 : fh * 0.3);
      if (knob)
        ellipsoid(f, hc, V3(0.015, 0.02, 0.015));
      else
        frustum(f, hc, 0.007, 0.007, rows > 1 ? 0.06 : 0.05, rows > 1 ? 0 : 2);
    }
}

void Builder::sofa(const Frame& f, double W, double D) {
  const double seat = rng_.uniform(0.38, 0.46), base = rng_.uniform(0.12, 0.25), arm = rng_.uniform(0.12, 0.25);
  const double bev = rng_.uniform(0.02, 0.05);
  for (int sx = -1; sx <= 1; sx += 2)
    for (int sy = -1; sy <= 1; sy += 2)
      frustum(f, V3(sx * (W / 2 - 0.08), sy * (D / 2 - 0.08), 0.04), 0.025, 0.02, 0.04);
  box(f, V3(0, 0, 0.08 + base / 2), V3(W / 2, D / 2, base / 2), bev);
  const int n = rng_.integer(1, 3);
  const double cw = (W - 2 * arm) / n;
  for (int k = 0; k < n; ++k) {
    box(f, V3(-W / 2 + arm + cw * (k + 0.5), 0.05, (0.08 + base + seat) / 2),
        V3(cw / 2 - 0.005, D / 2 - 0.12, (seat - 0.08 - base) / 2 + 0.02), bev);
    box(f, V3(-W / 2 + arm + cw * (k + 0.5), -D / 2 + 0.12, seat + 0.22), V3(cw / 2 - 0.005, 0.08, 0.2), bev);
  }
  box(f, V3(0, -D / 2 + 0.04, (0.08 + seat + 0.45) / 2), V3(W / 2, 0.04, (seat + 0.45 - 0.08) / 2), bev);
  for (int sx = -1; sx <= 1; sx += 2)
    box(f, V3(sx * (W / 2 - arm / 2), 0, (0.08 + seat + 0.2) / 2), V3(arm / 2, D / 2, (seat + 0.2 - 0.08) / 2), bev);
  if (rng_.chance(0.6))
    ellipsoid(f, V3(-W / 2 + arm + 0.2, -D / 2 + 0.3, seat + 0.2), V3(0.2, 0.08, 0.18), rng_.uniform(-0.4, 0.4));
  count("sofa");
}

void Builder::bed(const Frame& f, double W, double D) {  // W = width, D = length (headboard at -y)
  const double fh = rng_.uniform(0.2, 0.35), mh = rng_.uniform(0.15, 0.25);
  box(f, V3(0, 0, fh / 2), V3(W / 2, D / 2, fh / 2), bevel());
  box(f, V3(0, 0.02, fh + mh / 2), V3(W / 2 - 0.03, D / 2 - 0.04, mh / 2), rng_.uniform(0.03, 0.06));
  box(f, V3(0, -D / 2 + 0.03, rng_.uniform(0.45, 0.6)), V3(W / 2, 0.03, 0.25), bevel());
  const int pillows = W > 1.3 ? 2 : 1;
  for (int k = 0; k < pillows; ++k)
    ellipsoid(f, V3(-W / 2 + W * (k + 0.5) / pillows, -D / 2 + 0.3, fh + mh + 0.06), V3(W / pillows * 0.38, 0.2, 0.07),
              rng_.uniform(-0.2, 0.2));
  if (rng_.chance(0.6)) box(f, V3(0, D * 0.15, fh + mh + 0.02), V3(W / 2 + 0.02, D * 0.3, 0.025), 0.02);  // blanket
  count("bed");
}

void Builder::boxes(const Frame& f, double W, double D) {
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

void Builder::round_thing(const Frame& f, double W, double ceiling) {
  const auto kind = static_cast<RoundThing>(rng_.integer(0, 3));
  const double r = W / 2;
  switch (kind) {
    case RoundThing::bin: {  // or a barrel
      const double h = rng_.uniform(0.3, 0.9);
      frustum(f, V3(0, 0, h / 2), r * rng_.uniform(0.75, 1.0), r, h / 2);
      count("bin");
      break;
    }
    case RoundThing::plant: {  // pot + foliage
      const double h = rng_.uniform(0.25, 0.5);
      frustum(f, V3(0, 0, h / 2), r * 0.7, r, h / 2);
      const int n = rng_.integer(1, 4);
      for (int k = 0; k < n; ++k)
        ellipsoid(f, V3(rng_.uniform(-r, r) * 0.5, rng_.uniform(-r, r) * 0.5, h + rng_.uniform(0.1, 0.4)),
                  V3(r * rng_.uniform(0.6, 1.2), r * rng_.uniform(0.6, 1.2), r * rng_.uniform(0.6, 1.5)),
                  rng_.uniform(0, 3));
      count("plant");
      break;
    }
    case RoundThing::floor_lamp: {
      const double h = rng_.uniform(1.2, std::min(1.8, ceiling - 0.3));
      frustum(f, V3(0, 0, 0.015), r * 0.8, r * 0.75, 0.015);
      frustum(f, V3(0, 0, h / 2), 0.012, 0.012, h / 2);
      frustum(f, V3(0, 0, h), r, r * 0.6, rng_.uniform(0.1, 0.18));
      count("lamp");
      break;
    }
    case RoundThing::column:  // pillar, square or round
      if (rng_.chance(0.5))
        frustum(f, V3(0, 0, ceiling / 2), r, r, ceiling / 2);
      else
        box(f, V3(0, 0, ceiling / 2), V3(r, r, ceiling / 2), bevel());
      count("column");
      break;
  }
}

void Builder::pedestal_mesh(const Frame& f, double W) {
  const double h = rng_.uniform(0.3, 1.0);
  box(f, V3(0, 0, h / 2), V3(W / 2, W / 2, h / 2), bevel());
  double rad, hh;
  if (!mesh(f.child(V3(0, 0, h), 0), V3::Zero(), rng_.uniform(0.3, 0.7), rad, hh))
    ellipsoid(f, V3(0, 0, h + W * 0.35), V3::Constant(static_cast<float>(W * 0.35)));
  count("pedestal");
}

void Builder::desk(const Frame& f, double W, double D) {
  const double H = table(f, W, D);  // the equipment stands on the top actually drawn
  surfaces.pop_back();              // replaced below by the part of the top the monitor and keyboard leave free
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

void Builder::clutter(const Surface& s, double density) {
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
      r = clutter_item(s, c, r, hmax);
    }
    placed.emplace_back(x, y, r);
    ++k;
    count("clutter");
  }
}

double Builder::clutter_item(const Surface& s, const V3& c, double r, double hmax) {
  const auto kind = static_cast<ClutterItem>(rng_.integer(0, 5));
  const double h = std::min(hmax, rng_.uniform(0.03, 0.3));
  switch (kind) {
    case ClutterItem::box:
      box(s.f, c + V3(0, 0, h / 2), V3(r * 0.7, r * rng_.uniform(0.3, 0.7), h / 2), rng_.uniform(0, 0.01),
          rng_.uniform(0, M_PI));
      break;
    case ClutterItem::cup:  // or a can
      frustum(s.f, c + V3(0, 0, h / 2), r * 0.5, r * rng_.uniform(0.4, 0.6), h / 2);
      break;
    case ClutterItem::bottle: {
      const double hb = std::min(hmax, rng_.uniform(0.15, 0.32)), rb = rng_.uniform(0.025, 0.045);
      frustum(s.f, c + V3(0, 0, hb * 0.35), rb, rb, hb * 0.35);
      frustum(s.f, c + V3(0, 0, hb * 0.8), rb, rb * 0.35, hb * 0.1);
      frustum(s.f, c + V3(0, 0, hb * 0.95), rb * 0.35, rb * 0.35, hb * 0.05);
      return rb;
    }
    case ClutterItem::ball: {  // or a fruit
      const double rr = std::min(r, hmax / 2) * 0.8;
      ellipsoid(s.f, c + V3(0, 0, rr), V3(rr, rr, rr * rng_.uniform(0.85, 1.1)));
      break;
    }
    case ClutterItem::bowl:
      frustum(s.f, c + V3(0, 0, std::min(hmax, 0.06) / 2), r * 0.5, r, std::min(hmax, 0.06) / 2);
      break;
    case ClutterItem::book_stack: {  // lying flat
      double z = 0;
      const int m = rng_.integer(1, 4);
      for (int q = 0; q < m; ++q) {
        const double th = rng_.uniform(0.015, 0.05);
        if (z + th > hmax) break;
        box(s.f, c + V3(0, 0, z + th / 2), V3(r * 0.8, r * 0.6, th / 2), 0.002, rng_.uniform(-0.3, 0.3));
        z += th;
      }
      break;
    }
  }
  return r;
}

void Builder::books(const Surface& s) {
  double x = -s.hx + rng_.uniform(0, 0.1);
  while (x < s.hx - 0.02) {
    if (rng_.chance(0.12)) {
      x += rng_.uniform(0.05, 0.3);
      continue;
    }  // gap
    const double w = rng_.uniform(0.015, 0.06);
    if (x + w > s.hx) break;
    const double h = std::min(s.clearance, rng_.uniform(0.14, 0.32)), d = std::min(2 * s.hy, rng_.uniform(0.12, 0.26));
    if (h < 0.05) break;
    box(s.f, V3(static_cast<float>(x + w / 2), static_cast<float>(-s.hy + d / 2), static_cast<float>(h / 2)),
        V3(w / 2, d / 2, h / 2), 0.002);
    x += w + rng_.uniform(0, 0.004);
    count("book");
  }
}

}  // namespace spherenet::synth::indoor
