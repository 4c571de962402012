// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/synth/trajectory.hpp>
#include <spherenet/types.hpp>

#include <spherenet/util/random.hpp>

#include <algorithm>
#include <cmath>

namespace spherenet::synth {

void TrajectoryConfig::validate() const {
  if (!(fps > 0 && fps <= 1000)) throw InputError("fps must be in (0, 1000]");
  if (!(speed > 0 && speed <= 5)) throw InputError("camera speed must be in (0, 5] m/s");
  if (!(min_height > 0) || !(max_height >= min_height)) throw InputError("need 0 < min_height <= max_height");
  if (!(wall_margin >= 0) || !(obstacle_margin >= 0)) throw InputError("margins must be >= 0");
  if (!(min_look_distance > 0) || !(max_look_distance >= min_look_distance))
    throw InputError("need 0 < min_look_distance <= max_look_distance");
  if (!(room_change_probability >= 0 && room_change_probability <= 1))
    throw InputError("room_change_probability must be in [0, 1]");
  if (!(shake_translation >= 0) || !(shake_rotation_deg >= 0) || !(max_roll_deg >= 0 && max_roll_deg < 90))
    throw InputError("shake / roll amplitudes must be >= 0 (roll < 90 deg)");
}

namespace {

using V3d = Eigen::Vector3d;

V3d catmull_rom(const V3d& p0, const V3d& p1, const V3d& p2, const V3d& p3, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return 0.5 * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s2 + (-p0 + 3 * p1 - 3 * p2 + p3) * s3);
}

struct Shake {  // sum of sinusoids: smooth, zero-mean, bounded
  double amp[3][3], freq[3][3], phase[3][3];
  Shake(Rng& rng, double amplitude) {
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < 3; ++k) {
        amp[a][k] = amplitude * rng.uniform(0.3, 1.0) / 2.0;
        freq[a][k] = rng.uniform(0.3, 2.5);
        phase[a][k] = rng.uniform(0, 2 * M_PI);
      }
  }
  V3d at(double time) const {
    V3d v = V3d::Zero();
    for (int a = 0; a < 3; ++a)
      for (int k = 0; k < 3; ++k) v[a] += amp[a][k] * std::sin(2 * M_PI * freq[a][k] * time + phase[a][k]);
    return v;
  }
};

}  // namespace

std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> generate_trajectory(
    const FloorPlan& plan, const TrajectoryConfig& cfg, int num_frames, std::uint64_t seed) {
  cfg.validate();
  if (num_frames < 1) throw InputError("trajectory needs at least one frame");
  if (plan.rooms.empty()) throw InputError("trajectory: floor plan has no rooms");
  Rng rng(mix_seed(seed, 0x7a1ec));
  const double needed = num_frames * cfg.speed / cfg.fps;

  auto free_point = [&](int room, V3d& out) {
    const Rect2& r = plan.rooms[room];
    for (int k = 0; k < 200; ++k) {
      const double m = k < 100 ? cfg.obstacle_margin : 0.0;  // relax if the room is crowded
      const double x = rng.uniform(r.x0, r.x1), y = rng.uniform(r.y0, r.y1);
      if (plan.free(x, y, std::min(cfg.wall_margin, 0.45 * std::min(r.x1 - r.x0, r.y1 - r.y0)), m)) {
        out = V3d(x, y, rng.uniform(cfg.min_height, cfg.max_height));
        return true;
      }
    }
    return false;
  };
  auto look_target = [&](int room, const V3d& from) {
    const Rect2& r = plan.rooms[room];
    const double want = rng.uniform(cfg.min_look_distance, cfg.max_look_distance);
    V3d best(0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1), 0.8);
    double best_err = 1e30;
    for (int k = 0; k < 12; ++k) {
      const V3d q(rng.uniform(r.x0 + 0.1, r.x1 - 0.1), rng.uniform(r.y0 + 0.1, r.y1 - 0.1), rng.uniform(0.1, 1.3));
      const double d = (q - from).head<2>().norm();
      const double err = d < cfg.min_look_distance ? 1e6 + (cfg.min_look_distance - d) : std::fabs(d - want);
      if (err < best_err) {
        best_err = err;
        best = q;
      }
    }
    return best;
  };

  std::vector<V3d, Eigen::aligned_allocator<V3d>> pts, looks;
  int room = rng.integer(0, static_cast<int>(plan.rooms.size()) - 1);
  V3d p;
  if (!free_point(room, p)) throw InputError("trajectory: no free floor space in room " + std::to_string(room));
  pts.push_back(p);
  looks.push_back(look_target(room, p));
  double length = 0;
  // Spline length is about the polyline length; go a bit past what is needed.
  while (length < needed * 1.15 + 1.0) {
    std::vector<int> doors;
    for (int d = 0; d < static_cast<int>(plan.doors.size()); ++d)
      if (plan.doors[d].room_a == room || plan.doors[d].room_b == room) doors.push_back(d);
    if (!doors.empty() && rng.chance(cfg.room_change_probability)) {
      const auto& door = plan.doors[doors[rng.integer(0, static_cast<int>(doors.size()) - 1)]];
      const int next = door.room_a == room ? door.room_b : door.room_a;
      const double sgn = door.room_a == room ? 1.0 : -1.0;
      const V3d n(sgn * door.normal.x(), sgn * door.normal.y(), 0);
      const double h = rng.uniform(cfg.min_height, cfg.max_height);
      const V3d c(door.center.x(), door.center.y(), h);
      for (double off : {-0.7, 0.0, 0.7}) {
        const V3d q = c + off * n;
        length += (q - pts.back()).norm();
        pts.push_back(q);
        looks.push_back(c + 2.5 * n + V3d(0, 0, -0.5) + rng.uniform(-0.5, 0.5) * V3d(n.y(), -n.x(), 0));
      }
      room = next;
    } else {
      V3d q;
      bool ok = false;
      for (int k = 0; k < 10 && !ok; ++k) ok = free_point(room, q) && (q - pts.back()).head<2>().norm() > 0.8;
      if (!ok && !free_point(room, q)) throw InputError("trajectory: no free floor space");
      length += (q - pts.back()).norm();
      pts.push_back(q);
      looks.push_back(look_target(room, q));
    }
  }
  // pad the ends for Catmull-Rom
  pts.insert(pts.begin(), pts.front());
  looks.insert(looks.begin(), looks.front());
  pts.push_back(pts.back());
  looks.push_back(looks.back());

  // arc-length table over dense spline samples
  const int per_seg = 64;
  std::vector<double> s_table{0.0}, u_table{0.0};
  V3d prev = pts[1];
  const int segs = static_cast<int>(pts.size()) - 3;
  for (int i = 0; i < segs; ++i)
    for (int k = 1; k <= per_seg; ++k) {
      const double u = i + static_cast<double>(k) / per_seg;
      const V3d q = catmull_rom(pts[i], pts[i + 1], pts[i + 2], pts[i + 3], static_cast<double>(k) / per_seg);
      s_table.push_back(s_table.back() + (q - prev).norm());
      u_table.push_back(u);
      prev = q;
    }
  auto eval = [&](const std::vector<V3d, Eigen::aligned_allocator<V3d>>& P, double u) {
    const int i = std::min(segs - 1, static_cast<int>(u));
    return catmull_rom(P[i], P[i + 1], P[i + 2], P[i + 3], u - i);
  };
  const Shake shake_t(rng, cfg.shake_translation), shake_r(rng, cfg.shake_rotation_deg * M_PI / 180);
  const double roll_amp = cfg.max_roll_deg * M_PI / 180 * rng.uniform(0.3, 1.0);
  const double roll_f = rng.uniform(0.03, 0.1), roll_ph = rng.uniform(0, 2 * M_PI);

  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> poses;
  poses.reserve(num_frames);
  std::size_t j = 0;
  for (int f = 0; f < num_frames; ++f) {
    const double time = f / cfg.fps;
    const double s = std::min(s_table.back(), time * cfg.speed);
    while (j + 1 < s_table.size() && s_table[j + 1] < s) ++j;
    const double span = j + 1 < s_table.size() ? s_table[j + 1] - s_table[j] : 1.0;
    const double a = span > 0 && j + 1 < s_table.size() ? (s - s_table[j]) / span : 0.0;
    const double u = j + 1 < u_table.size() ? u_table[j] + a * (u_table[j + 1] - u_table[j]) : u_table[j];
    const V3d pos = eval(pts, u) + shake_t.at(time);
    V3d fwd = eval(looks, u) - pos;
    if (fwd.head<2>().norm() < 1e-3) fwd = V3d(1, 0, -0.3);
    fwd.normalize();
    const V3d right = fwd.cross(V3d::UnitZ()).normalized();
    const V3d down = fwd.cross(right);
    Eigen::Matrix3d R;
    R.col(0) = right;
    R.col(1) = down;
    R.col(2) = fwd;
    const V3d jitter = shake_r.at(time + 17.0);
    const double roll = roll_amp * std::sin(2 * M_PI * roll_f * time + roll_ph);
    R = R * Eigen::AngleAxisd(roll + jitter.z(), V3d::UnitZ()) * Eigen::AngleAxisd(jitter.x(), V3d::UnitX()) *
        Eigen::AngleAxisd(jitter.y(), V3d::UnitY());
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = pos;
    poses.push_back(T);
  }
  return poses;
}

}  // namespace spherenet::synth
