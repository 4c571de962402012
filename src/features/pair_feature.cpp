// SPDX-License-Identifier: BSD-3-Clause
#include "features/pair_feature.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace spherenet {

bool darboux_pair_feature(const Eigen::Vector4f& p1, const Eigen::Vector4f& n1, const Eigen::Vector4f& p2,
                          const Eigen::Vector4f& n2, PairFeature& out) {
  out = PairFeature{};
  Eigen::Vector4f line = p2 - p1;
  line[3] = 0.f;
  const float distance = line.norm();
  if (distance == 0.f) return false;
  Eigen::Vector4f source = n1, target = n2;
  source[3] = target[3] = 0.f;
  const float cos1 = source.dot(line) / distance, cos2 = target.dot(line) / distance;
  // The frame sits at the point whose normal is nearer to the line, so that (p1, p2) and (p2, p1) agree.
  float phi = cos1;
  if (std::acos(std::fabs(cos1)) > std::acos(std::fabs(cos2))) {
    std::swap(source, target);
    line *= -1.f;
    phi = -cos2;
  }
  Eigen::Vector4f v = line.cross3(source);
  v[3] = 0.f;
  const float v_norm = v.norm();
  if (v_norm == 0.f) return false;
  v /= v_norm;
  const Eigen::Vector4f w = source.cross3(v);
  out.theta = std::atan2(w.dot(target), source.dot(target));
  out.alpha = v.dot(target);
  out.phi = phi;
  out.distance = distance;
  return true;
}

}  // namespace spherenet
