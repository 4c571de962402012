// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/synth/trajectory.hpp>
#include <spherenet/types.hpp>

#include <spherenet/util/random.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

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

using V3dVector = std::vector<V3d, Eigen::aligned_allocator<V3d>>;
using Poses = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

// The walk's waypoints (camera positions) and the point the camera looks at from each: wander inside a
// room, or step through a door into the neighbouring room.
class WaypointWalk {
 public:
  WaypointWalk(const FloorPlan& plan, const TrajectoryConfig& cfg, Rng& rng) : plan_(plan), cfg_(cfg), rng_(rng) {}

  // Waypoints until the polyline is `length` long.
  void walk(double length) {
    room_ = rng_.integer(0, static_cast<int>(plan_.rooms.size()) - 1);
    V3d p;
    if (!free_point(room_, p)) throw InputError("trajectory: no free floor space in room " + std::to_string(room_));
    pts.push_back(p);
    looks.push_back(look_target(room_, p));
    while (length_ < length) {
      const std::vector<int> doors = doors_of(room_);
      if (!doors.empty() && rng_.chance(cfg_.room_change_probability))
        through_door(plan_.doors[doors[rng_.integer(0, static_cast<int>(doors.size()) - 1)]]);
      else
        within_room();
    }
  }

  V3dVector pts, looks;

 private:
  bool free_point(int room, V3d& out) {
    const Rect2& r = plan_.rooms[room];
    for (int k = 0; k < 200; ++k) {
      const double m = k < 100 ? cfg_.obstacle_margin : 0.0;  // relax if the room is crowded
      const double x = rng_.uniform(r.x0, r.x1), y = rng_.uniform(r.y0, r.y1);
      if (plan_.free(x, y, std::min(cfg_.wall_margin, 0.45 * std::min(r.x1 - r.x0, r.y1 - r.y0)), m)) {
        out = V3d(x, y, rng_.uniform(cfg_.min_height, cfg_.max_height));
        return true;
      }
    }
    return false;
  }

  // Of 12 random points in the room, the one nearest the drawn look distance (and not too close).
  V3d look_target(int room, const V3d& from) {
    const Rect2& r = plan_.rooms[room];
    const double want = rng_.uniform(cfg_.min_look_distance, cfg_.max_look_distance);
    V3d best(0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1), 0.8);
    double best_err = 1e30;
    for (int k = 0; k < 12; ++k) {
      const V3d q(rng_.uniform(r.x0 + 0.1, r.x1 - 0.1), rng_.uniform(r.y0 + 0.1, r.y1 - 0.1), rng_.uniform(0.1, 1.3));
      const double d = (q - from).head<2>().norm();
      const double err = d < cfg_.min_look_distance ? 1e6 + (cfg_.min_look_distance - d) : std::fabs(d - want);
      if (err < best_err) {
        best_err = err;
        best = q;
      }
    }
    return best;
  }

  std::vector<int> doors_of(int room) const {
    std::vector<int> doors;
    for (int d = 0; d < static_cast<int>(plan_.doors.size()); ++d)
      if (plan_.doors[d].room_a == room || plan_.doors[d].room_b == room) doors.push_back(d);
    return doors;
  }

  // Three waypoints across the door, looking ahead into the next room.
  void through_door(const FloorPlan::Door& door) {
    const int next = door.room_a == room_ ? door.room_b : door.room_a;
    const double sgn = door.room_a == room_ ? 1.0 : -1.0;
    const V3d n(sgn * door.normal.x(), sgn * door.normal.y(), 0);
    const double h = rng_.uniform(cfg_.min_height, cfg_.max_height);
    const V3d c(door.center.x(), door.center.y(), h);
    for (double off : {-0.7, 0.0, 0.7}) {
      const V3d q = c + off * n;
      length_ += (q - pts.back()).norm();
      pts.push_back(q);
      looks.push_back(c + 2.5 * n + V3d(0, 0, -0.5) + rng_.uniform(-0.5, 0.5) * V3d(n.y(), -n.x(), 0));
    }
    room_ = next;
  }

  // A free point of the current room, preferably not right next to the last waypoint.
  void within_room() {
    V3d q;
    bool ok = false;
    for (int k = 0; k < 10 && !ok; ++k) ok = free_point(room_, q) && (q - pts.back()).head<2>().norm() > 0.8;
    if (!ok && !free_point(room_, q)) throw InputError("trajectory: no free floor space");
    length_ += (q - pts.back()).norm();
    pts.push_back(q);
    looks.push_back(look_target(room_, q));
  }

  const FloorPlan& plan_;
  const TrajectoryConfig& cfg_;
  Rng& rng_;
  int room_ = 0;
  double length_ = 0;
};

// Catmull-Rom splines through padded control points, sampled by arc length.
class ArcLengthSpline {
 public:
  // Pads the ends of both control polygons (the spline passes through every original point).
  ArcLengthSpline(V3dVector pts, V3dVector looks) : pts_(std::move(pts)), looks_(std::move(looks)) {
    pts_.insert(pts_.begin(), pts_.front());
    looks_.insert(looks_.begin(), looks_.front());
    pts_.push_back(pts_.back());
    looks_.push_back(looks_.back());
    build_table();
  }

  double length() const { return s_table_.back(); }
  // The spline parameter at arc length s; calls must come with non-decreasing s (j: the table cursor).
  double parameter(double s, std::size_t& j) const {
    while (j + 1 < s_table_.size() && s_table_[j + 1] < s) ++j;
    const double span = j + 1 < s_table_.size() ? s_table_[j + 1] - s_table_[j] : 1.0;
    const double a = span > 0 && j + 1 < s_table_.size() ? (s - s_table_[j]) / span : 0.0;
    return j + 1 < u_table_.size() ? u_table_[j] + a * (u_table_[j + 1] - u_table_[j]) : u_table_[j];
  }
  V3d position(double u) const { return eval(pts_, u); }
  V3d look(double u) const { return eval(looks_, u); }

 private:
  // Arc-length table over dense spline samples.
  void build_table() {
    const int per_seg = 64;
    s_table_ = {0.0};
    u_table_ = {0.0};
    V3d prev = pts_[1];
    segs_ = static_cast<int>(pts_.size()) - 3;
    for (int i = 0; i < segs_; ++i)
      for (int k = 1; k <= per_seg; ++k) {
        const double u = i + static_cast<double>(k) / per_seg;
        const V3d q = catmull_rom(pts_[i], pts_[i + 1], pts_[i + 2], pts_[i + 3], static_cast<double>(k) / per_seg);
        s_table_.push_back(s_table_.back() + (q - prev).norm());
        u_table_.push_back(u);
        prev = q;
      }
  }
  V3d eval(const V3dVector& P, double u) const {
    const int i = std::min(segs_ - 1, static_cast<int>(u));
    return catmull_rom(P[i], P[i + 1], P[i + 2], P[i + 3], u - i);
  }

  V3dVector pts_, looks_;
  std::vector<double> s_table_, u_table_;
  int segs_ = 0;
};

// The hand's motion on top of the path: positional and rotational shake, a slow roll.
struct HandMotion {
  HandMotion(Rng& rng, const TrajectoryConfig& cfg)
      : shake_t(rng, cfg.shake_translation),
        shake_r(rng, cfg.shake_rotation_deg * M_PI / 180),
        roll_amp(cfg.max_roll_deg * M_PI / 180 * rng.uniform(0.3, 1.0)),
        roll_f(rng.uniform(0.03, 0.1)),
        roll_ph(rng.uniform(0, 2 * M_PI)) {}

  // Camera at `pos` (shake included) looking towards `target` (x right, y down, z forward), rolled.
  Eigen::Isometry3d pose(const V3d& pos, const V3d& target, double time) const {
    V3d fwd = target - pos;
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
    return T;
  }

  const Shake shake_t, shake_r;
  const double roll_amp, roll_f, roll_ph;
};

}  // namespace

Poses generate_trajectory(const FloorPlan& plan, const TrajectoryConfig& cfg, int num_frames, std::uint64_t seed) {
  cfg.validate();
  if (num_frames < 1) throw InputError("trajectory needs at least one frame");
  if (plan.rooms.empty()) throw InputError("trajectory: floor plan has no rooms");
  Rng rng(mix_seed(seed, 0x7a1ec));
  const double needed = num_frames * cfg.speed / cfg.fps;

  WaypointWalk walk(plan, cfg, rng);
  walk.walk(needed * 1.15 + 1.0);  // spline length is about the polyline length; go a bit past what is needed
  const ArcLengthSpline spline(std::move(walk.pts), std::move(walk.looks));
  const HandMotion hand(rng, cfg);

  Poses poses;
  poses.reserve(num_frames);
  std::size_t j = 0;
  for (int f = 0; f < num_frames; ++f) {
    const double time = f / cfg.fps;
    const double u = spline.parameter(std::min(spline.length(), time * cfg.speed), j);
    const V3d pos = spline.position(u) + hand.shake_t.at(time);
    poses.push_back(hand.pose(pos, spline.look(u), time));
  }
  return poses;
}

}  // namespace spherenet::synth
