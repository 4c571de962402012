#include <spherenet/features/lrf.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

namespace spherenet {

Eigen::Vector3f lrf_z_axis(const Points& cloud, const std::vector<int>& support, const Point& keypoint,
                           float radius) {
  const Eigen::Vector3d p = keypoint.cast<double>();
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  double weight_sum = 0.0;
  int used = 0;
  for (int idx : support) {
    const Eigen::Vector3d q = cloud[static_cast<std::size_t>(idx)].cast<double>() - p;
    const double d = q.norm();
    if (d > radius) continue;
    const double w = radius - d;  // paper eq. 3: nearer points weigh more
    M.noalias() += w * q * q.transpose();
    weight_sum += w;
    ++used;
  }
  if (used < 3 || weight_sum <= 0.0) return Eigen::Vector3f::UnitZ();
  M /= weight_sum;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(M);
  Eigen::Vector3d z = solver.eigenvectors().col(0);  // eigenvalues ascending: col 0 = local normal

  // Sign: the weighted mass of the patch along z decides (continuous in the data, so it is stable
  // when the patch is resampled); a vanishing mass falls back to counting points on each side.
  double mass = 0.0;
  int above = 0, below = 0;
  for (int idx : support) {
    const Eigen::Vector3d q = cloud[static_cast<std::size_t>(idx)].cast<double>() - p;
    const double d = q.norm();
    if (d > radius) continue;
    const double h = q.dot(z);
    mass += (radius - d) * h;
    above += h > 0.0;
    below += h < 0.0;
  }
  const double scale = weight_sum * radius;
  if (std::abs(mass) > 1e-9 * scale) {
    if (mass < 0.0) z = -z;
  } else if (above != below) {
    if (below > above) z = -z;
  }
  return z.normalized().cast<float>();
}

Eigen::Matrix3f rotation_to_positive_z(const Eigen::Vector3f& z_in) {
  // Double precision: near the south pole 1 + c is tiny and float would lose the rotation's accuracy.
  const Eigen::Vector3d z = z_in.cast<double>().normalized();
  const double c = z.z();
  if (c > 1.0 - 1e-12) return Eigen::Matrix3f::Identity();
  if (c < -1.0 + 1e-12) return Eigen::Vector3f(1.f, -1.f, -1.f).asDiagonal();  // 180 deg about X
  // Rodrigues for the shortest arc z -> Z: v = z x Z, R = I + [v]x + [v]x^2 / (1 + c).
  const Eigen::Vector3d v = z.cross(Eigen::Vector3d::UnitZ());
  Eigen::Matrix3d vx;
  vx << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return (Eigen::Matrix3d::Identity() + vx + vx * vx / (1.0 + c)).cast<float>();
}

}  // namespace spherenet
