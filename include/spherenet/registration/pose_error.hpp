// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The two error measures of an estimate against a ground truth (RRE, RTE), in the core so that the
// register app and the library's users need not link the evaluation library for them.
#include <Eigen/Core>

namespace spherenet {

/// Relative rotation error in degrees (in [0, 180]).
double rotation_error_deg(const Eigen::Matrix3d& R_gt, const Eigen::Matrix3d& R_est);
/// Relative translation error in metres.
double translation_error(const Eigen::Vector3d& t_gt, const Eigen::Vector3d& t_est);

}  // namespace spherenet
