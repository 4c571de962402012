// SPDX-License-Identifier: BSD-3-Clause
// Vehicle path: the route's centre line with rounded corners, offset into the right-hand lane, sampled at the
// scan rate. Arc length is measured on the offset (driven) path so the speed is the vehicle's.
#include <spherenet/synth/outdoor_drive.hpp>
#include <spherenet/types.hpp>

#include <spherenet/util/random.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace spherenet::synth {

void OutdoorDriveConfig::validate() const {
  if (!(speed > 0.1 && speed <= 50)) throw InputError("speed must be in (0.1, 50] m/s");
  if (!(speed_variation >= 0 && speed_variation < 0.9)) throw InputError("speed variation must be in [0, 0.9)");
  if (!(scan_rate >= 1 && scan_rate <= 50)) throw InputError("scan rate must be in [1, 50] Hz");
  if (!(std::fabs(lane_offset) <= 10)) throw InputError("lane offset must be in [-10, 10] m");
  if (!(sensor_height >= 0.3 && sensor_height <= 5)) throw InputError("sensor height must be in [0.3, 5] m");
  if (!(turn_radius >= 3 && turn_radius <= 30)) throw InputError("turn radius must be in [3, 30] m");
  if (!(turn_radius > std::fabs(lane_offset) + 1)) throw InputError("turn radius must exceed |lane offset| + 1 m");
}

double required_route_length(const OutdoorDriveConfig& c, int num_scans) {
  return num_scans * c.speed * (1 + c.speed_variation) / c.scan_rate + 2 * c.turn_radius + 10;
}

Poses generate_drive(const OutdoorScene& scene, const OutdoorDriveConfig& c, int num_scans, std::uint64_t seed) {
  c.validate();
  if (num_scans < 1) throw InputError("need at least one scan");
  const auto& nodes = scene.route.nodes;
  if (nodes.size() < 2) throw InputError("route needs at least two nodes");
  // 1. centre line with corner arcs, densely sampled (point + unit tangent)
  using V2 = Eigen::Vector2d;
  std::vector<V2, Eigen::aligned_allocator<V2>> pts, tan;
  const double step = 0.05;
  auto line = [&](const V2& a, const V2& b) {
    const double L = (b - a).norm();
    const V2 t = (b - a) / L;
    for (double s = 0; s < L; s += step) {
      pts.push_back(a + s * t);
      tan.push_back(t);
    }
  };
  const double r = std::min(c.turn_radius, 0.45 * scene.pitch);
  V2 cur = nodes[0];
  for (std::size_t i = 1; i < nodes.size(); ++i) {
    const V2 t_in = (nodes[i] - nodes[i - 1]).normalized();
    if (i + 1 == nodes.size()) {
      line(cur, nodes[i]);
      break;
    }
    const V2 t_out = (nodes[i + 1] - nodes[i]).normalized();
    const double cross = t_in.x() * t_out.y() - t_in.y() * t_out.x();
    if (std::fabs(cross) < 1e-9) continue;  // straight on: keep going
    const V2 p0 = nodes[i] - r * t_in;
    line(cur, p0);
    const V2 normal_in(-t_in.y() * cross, t_in.x() * cross);  // towards the turn centre
    const V2 centre = p0 + r * normal_in;
    const double a0 = std::atan2(p0.y() - centre.y(), p0.x() - centre.x());
    const double sweep = (M_PI / 2) * (cross > 0 ? 1 : -1);
    const int n = std::max(2, static_cast<int>(std::fabs(sweep) * r / step));
    for (int k = 0; k < n; ++k) {
      const double a = a0 + sweep * k / n;
      pts.emplace_back(centre.x() + r * std::cos(a), centre.y() + r * std::sin(a));
      const V2 radial(std::cos(a), std::sin(a));
      tan.push_back(cross > 0 ? V2(-radial.y(), radial.x()) : V2(radial.y(), -radial.x()));
    }
    cur = nodes[i] + r * t_out;
  }
  // 2. offset to the right-hand lane, arc length along the driven path
  std::vector<double> arc(pts.size(), 0.0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pts[i] += c.lane_offset * V2(tan[i].y(), -tan[i].x());
    if (i) arc[i] = arc[i - 1] + (pts[i] - pts[i - 1]).norm();
  }
  // 3. sample at the scan times with a slowly varying speed
  Rng rng(seed);
  const double w1 = 2 * M_PI / rng.uniform(30.0, 60.0), w2 = 2 * M_PI / rng.uniform(9.0, 17.0);
  const double f1 = rng.uniform(0.0, 2 * M_PI), f2 = rng.uniform(0.0, 2 * M_PI);
  Poses out;
  double s = 0;
  std::size_t j = 0;
  for (int k = 0; k < num_scans; ++k) {
    const double t = k / c.scan_rate;
    if (k)
      s +=
          c.speed * (1 + c.speed_variation * (0.6 * std::sin(w1 * t + f1) + 0.4 * std::sin(w2 * t + f2))) / c.scan_rate;
    while (j + 1 < arc.size() && arc[j + 1] <= s) ++j;
    if (j + 1 >= arc.size()) throw InputError("route too short for " + std::to_string(num_scans) + " scans");
    const double u = (s - arc[j]) / std::max(1e-9, arc[j + 1] - arc[j]);
    const V2 p = (1 - u) * pts[j] + u * pts[j + 1];
    const V2 tg = ((1 - u) * tan[j] + u * tan[j + 1]).normalized();
    const Eigen::Vector2d g = scene.terrain_gradient(p.x(), p.y());
    const Eigen::Vector3d up = Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
    Eigen::Vector3d fwd(tg.x(), tg.y(), 0.0);
    fwd = (fwd - fwd.dot(up) * up).normalized();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear().col(0) = fwd;
    T.linear().col(1) = up.cross(fwd);
    T.linear().col(2) = up;
    T.translation() = Eigen::Vector3d(p.x(), p.y(), scene.terrain(p.x(), p.y())) + c.sensor_height * up;
    out.push_back(T);
  }
  return out;
}

}  // namespace spherenet::synth
