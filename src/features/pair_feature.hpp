// SPDX-License-Identifier: BSD-3-Clause
// The point-pair feature of FPFH (Rusu, Blodow and Beetz, ICRA 2009): the relation of two oriented points
// in the Darboux frame of the one whose normal is closer to the line between them.
#pragma once

#include <Eigen/Core>

namespace spherenet {

struct PairFeature {
  float theta = 0.f;     ///< atan2 of the target normal in the frame's (w, u) plane
  float alpha = 0.f;     ///< target normal . v
  float phi = 0.f;       ///< source normal . unit line from source to target
  float distance = 0.f;  ///< |p2 - p1|
};

/// The feature of (p1, n1) and (p2, n2) (w components ignored; normals unit length). False, and every field
/// 0, when the points coincide or the line between them is parallel to the chosen source normal.
bool darboux_pair_feature(const Eigen::Vector4f& p1, const Eigen::Vector4f& n1, const Eigen::Vector4f& p2,
                          const Eigen::Vector4f& n2, PairFeature& out);

}  // namespace spherenet
