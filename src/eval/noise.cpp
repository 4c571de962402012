#include <spherenet/eval/noise.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>

namespace spherenet::eval {

double NoiseConfig::level() const {
  if (intensity >= 0) return intensity;
  switch (type) {
    case 1: case 2: case 4: return 0.05;
    case 3: return 0.05;
    default: return 0.0;
  }
}

std::string NoiseConfig::label() const {
  if (type == 0) return "none";
  static const char* names[] = {"", "sigma", "a", "ratio", "sigma"};
  std::ostringstream ss;
  ss << "noise" << type << "(" << (type >= 1 && type <= 4 ? names[type] : "?") << "=" << level() << ")";
  return ss.str();
}

Points apply_noise(const Points& cloud, const NoiseConfig& config, std::uint64_t seed,
                   const Eigen::Vector3d& origin) {
  if (config.type < 0 || config.type > 4)
    throw InputError("unknown noise type " + std::to_string(config.type) + " (0-4)");
  const double level = config.level();
  if (!(level >= 0) || (config.type == 3 && level > 1.0))
    throw InputError("invalid noise intensity " + std::to_string(level));
  Points out = cloud;
  if (config.type == 0 || level == 0) return out;
  std::mt19937_64 rng(seed);
  if (config.type == 1) {
    std::normal_distribution<double> n(0.0, level);
    for (auto& p : out)
      for (int k = 0; k < 3; ++k) p[k] += float(std::clamp(n(rng), -level, level));
  } else if (config.type == 2) {
    std::uniform_real_distribution<double> u(-level, level);
    for (auto& p : out)
      for (int k = 0; k < 3; ++k) p[k] += float(u(rng));
  } else if (config.type == 3) {
    // Choose round(ratio * n) distinct points (partial Fisher-Yates), displace each by N(0, 0.5^2).
    const std::size_t n = out.size();
    const auto m = std::size_t(std::llround(level * double(n)));
    std::vector<std::size_t> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    std::normal_distribution<double> g(0.0, config.outlier_sigma);
    for (std::size_t k = 0; k < m && k < n; ++k) {
      std::uniform_int_distribution<std::size_t> pick(k, n - 1);
      std::swap(idx[k], idx[pick(rng)]);
      auto& p = out[idx[k]];
      for (int c = 0; c < 3; ++c) p[c] += float(g(rng));
    }
  } else {  // type 4: depth noise along the viewing ray
    std::normal_distribution<double> n(0.0, level);
    for (auto& p : out) {
      const Eigen::Vector3d ray = p.cast<double>() - origin;
      const double len = ray.norm();
      const double d = n(rng);  // drawn for every point so the stream does not depend on geometry
      if (len > 1e-9) p += (ray / len * d).cast<float>();
    }
  }
  return out;
}

Eigen::Matrix3d random_rotation(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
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
