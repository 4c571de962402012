// SPDX-License-Identifier: BSD-3-Clause
// Spinning LiDAR model: rays in a fixed (azimuth, elevation) lattice, closest hit, then the sensor model
// (incidence / signal-strength dropout, Gaussian range noise, intensity) with stateless per-ray random numbers.
#include <spherenet/synth/lidar.hpp>

#include <spherenet/util/random.hpp>

#include <algorithm>
#include <cmath>

namespace spherenet::synth {

std::vector<double> hdl64e_elevations() {
  // Facts of the HDL-64E (S2) layout: two blocks of 32 lasers, the upper one ~1/3 deg apart, the lower ~1/2 deg.
  std::vector<double> e;
  for (int i = 0; i < 32; ++i) e.push_back(2.0 - i * (2.0 + 8.33) / 31.0);
  for (int i = 0; i < 32; ++i) e.push_back(-8.83 - i * (24.8 - 8.83) / 31.0);
  return e;
}

void LidarConfig::validate() const {
  if (elevations_deg.empty() || elevations_deg.size() > 512) throw InputError("lidar: need 1 to 512 beams");
  for (double e : elevations_deg)
    if (!(e > -90 && e < 90)) throw InputError("lidar: beam elevations must be in (-90, 90) deg");
  if (azimuth_steps < 8 || azimuth_steps > 20000) throw InputError("lidar: azimuth steps must be in [8, 20000]");
  if (!(min_range >= 0) || !(max_range > min_range) || max_range > 1000)
    throw InputError("lidar: need 0 <= min_range < max_range <= 1000 m");
  if (!(range_sigma >= 0 && range_sigma <= 1)) throw InputError("lidar: range sigma must be in [0, 1] m");
  if (!(max_incidence_deg > 0 && max_incidence_deg <= 90))
    throw InputError("lidar: max incidence must be in (0, 90] deg");
  if (!(reference_range > 0)) throw InputError("lidar: reference range must be > 0");
  if (!(signal_min >= 0) || !(signal_full > signal_min) || signal_full > 1)
    throw InputError("lidar: need 0 <= signal_min < signal_full <= 1");
  if (!(random_dropout >= 0 && random_dropout < 1)) throw InputError("lidar: random dropout must be in [0, 1)");
  if (!(intensity_sigma >= 0 && intensity_sigma <= 1)) throw InputError("lidar: intensity sigma must be in [0, 1]");
}

LidarScan scan_lidar(const Geometry& geo, const std::vector<float>& refl, const Eigen::Isometry3d& T_ws,
                     const LidarConfig& c, std::uint64_t seed) {
  c.validate();
  const int B = static_cast<int>(c.elevations_deg.size()), N = c.azimuth_steps;
  std::vector<float> sin_el(B), cos_el(B);
  for (int b = 0; b < B; ++b) {
    const double e = c.elevations_deg[b] * M_PI / 180.0;
    sin_el[b] = static_cast<float>(std::sin(e));
    cos_el[b] = static_cast<float>(std::cos(e));
  }
  const Eigen::Matrix3f R = T_ws.linear().cast<float>();
  const Eigen::Vector3f o = T_ws.translation().cast<float>();
  const float cos_max_inc = static_cast<float>(std::cos(c.max_incidence_deg * M_PI / 180.0));
  const std::uint64_t s_keep = mix_seed(seed, 1), s_range = mix_seed(seed, 2), s_int = mix_seed(seed, 3);
  const std::size_t total = static_cast<std::size_t>(N) * B;
  std::vector<float> range(total, -1.f), truth(total, 0.f), inten(total, 0.f);
#pragma omp parallel for schedule(dynamic, 8)
  for (int a = 0; a < N; ++a) {
    const double az = 2 * M_PI * a / N;
    const float ca = static_cast<float>(std::cos(az)), sa = static_cast<float>(std::sin(az));
    for (int b = 0; b < B; ++b) {
      const std::size_t id = static_cast<std::size_t>(a) * B + b;
      const Eigen::Vector3f d_s(cos_el[b] * ca, cos_el[b] * sa, sin_el[b]);
      Ray ray{o, R * d_s, 1e-3f, static_cast<float>(c.max_range)};
      const Hit h = geo.intersect(ray);
      if (!h.valid()) continue;
      const float cos_inc = std::fabs(h.normal.dot(ray.direction));
      if (cos_inc < cos_max_inc) continue;
      const float rf = h.shape >= 0 && h.shape < static_cast<int>(refl.size()) ? refl[h.shape] : 0.3f;
      const double fall = std::min(1.0, std::pow(c.reference_range / h.t, 2));
      const double signal = rf * cos_inc * fall;
      const double p =
          std::clamp((signal - c.signal_min) / (c.signal_full - c.signal_min), 0.0, 1.0) * (1 - c.random_dropout);
      if (!(hash_uniform(s_keep, id) < p)) continue;
      double r = h.t;
      double in = rf * cos_inc;
      if (c.noise) {
        r += c.range_sigma * hash_normal(s_range, id);
        in += c.intensity_sigma * hash_normal(s_int, id);
      }
      if (r < c.min_range || r > c.max_range) continue;
      range[id] = static_cast<float>(r);
      truth[id] = h.t;
      inten[id] = static_cast<float>(std::clamp(in, 0.0, 1.0));
    }
  }
  LidarScan out;
  std::size_t n = 0;
  for (float r : range) n += r >= 0.f;
  out.points.reserve(n);
  out.intensity.reserve(n);
  out.true_range.reserve(n);
  for (int a = 0; a < N; ++a) {
    const double az = 2 * M_PI * a / N;
    const float ca = static_cast<float>(std::cos(az)), sa = static_cast<float>(std::sin(az));
    for (int b = 0; b < B; ++b) {
      const std::size_t id = static_cast<std::size_t>(a) * B + b;
      if (range[id] < 0.f) continue;
      out.points.emplace_back(range[id] * Eigen::Vector3f(cos_el[b] * ca, cos_el[b] * sa, sin_el[b]));
      out.intensity.push_back(inten[id]);
      out.true_range.push_back(truth[id]);
    }
  }
  return out;
}

}  // namespace spherenet::synth
