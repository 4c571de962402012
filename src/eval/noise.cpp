// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/eval/noise.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <spherenet/util/random.hpp>

#include <sstream>

namespace spherenet::eval {

NoiseType parse_noise_type(const std::string& text) {
  if (text == "none" || text == "0") return NoiseType::None;
  if (text.size() == 1 && text[0] >= '1' && text[0] <= '4') return static_cast<NoiseType>(text[0] - '0');
  throw InputError("unknown noise type '" + text + "' (none or 1-4)");
}

double NoiseConfig::level() const {
  if (intensity >= 0) return intensity;
  // The paper's default intensity is 5 cm (or 5% outliers) for every type.
  return type == NoiseType::None ? 0.0 : 0.05;
}

std::string NoiseConfig::label() const {
  if (type == NoiseType::None) return "none";
  const char* parameter = type == NoiseType::Uniform ? "a" : type == NoiseType::Outliers ? "ratio" : "sigma";
  std::ostringstream ss;
  ss << "noise" << paper_number(type) << "(" << parameter << "=" << level() << ")";
  return ss.str();
}

Points apply_noise(const Points& cloud, const NoiseConfig& config, std::uint64_t seed, const Eigen::Vector3d& origin) {
  const int number = paper_number(config.type);
  if (number < 0 || number > 4) throw InputError("unknown noise type " + std::to_string(number) + " (0-4)");
  const double level = config.level();
  if (!(level >= 0) || (config.type == NoiseType::Outliers && level > 1.0))
    throw InputError("invalid noise intensity " + std::to_string(level));
  Points out = cloud;
  if (config.type == NoiseType::None || level == 0) return out;
  Rng rng(seed);
  switch (config.type) {
    case NoiseType::Gaussian:
      for (auto& p : out)
        for (int k = 0; k < 3; ++k) p[k] += float(std::clamp(level * rng.normal(), -level, level));
      break;
    case NoiseType::Uniform:
      for (auto& p : out)
        for (int k = 0; k < 3; ++k) p[k] += float(rng.uniform(-level, level));
      break;
    case NoiseType::Outliers: {
      // Choose round(ratio * n) distinct points (partial Fisher-Yates), displace each by N(0, 0.5^2).
      const std::size_t n = out.size();
      const auto m = std::size_t(std::llround(level * double(n)));
      std::vector<std::size_t> idx(n);
      std::iota(idx.begin(), idx.end(), 0);
      for (std::size_t k = 0; k < m && k < n; ++k) {
        std::swap(idx[k], idx[k + rng.next() % (n - k)]);
        auto& p = out[idx[k]];
        for (int c = 0; c < 3; ++c) p[c] += float(config.outlier_sigma * rng.normal());
      }
      break;
    }
    case NoiseType::Depth:
      for (auto& p : out) {
        const Eigen::Vector3d ray = p.cast<double>() - origin;
        const double len = ray.norm();
        const double d = level * rng.normal();  // drawn for every point so the stream does not depend on geometry
        if (len > 1e-9) p += (ray / len * d).cast<float>();
      }
      break;
    case NoiseType::None: break;
  }
  return out;
}

Eigen::Matrix3d random_rotation(std::uint64_t seed) {
  Rng rng(seed);
  const double w = rng.normal(), x = rng.normal(), y = rng.normal(), z = rng.normal();
  Eigen::Quaterniond q(w, x, y, z);
  q.normalize();
  return q.toRotationMatrix();
}

Points rotate_points(const Points& cloud, const Eigen::Matrix3d& R) {
  Points out;
  out.reserve(cloud.size());
  const Eigen::Matrix3f Rf = R.cast<float>();
  for (const auto& p : cloud) out.push_back(Rf * p);
  return out;
}

}  // namespace spherenet::eval

namespace spherenet::eval {

void rotate_gt(const Eigen::Matrix3d& R_source, const Eigen::Matrix3d& R_target, Eigen::Matrix4d& T_gt,
               Matrix6d& info) {
  Eigen::Matrix4d Ms = Eigen::Matrix4d::Identity(), Mt = Eigen::Matrix4d::Identity();
  Ms.topLeftCorner<3, 3>() = R_source;
  Mt.topLeftCorner<3, 3>() = R_target;
  T_gt = Mt * T_gt * Ms.transpose();
  Matrix6d D = Matrix6d::Zero();
  D.topLeftCorner<3, 3>() = R_source;
  D.bottomRightCorner<3, 3>() = R_source;
  info = D * info * D.transpose();
}

}  // namespace spherenet::eval
