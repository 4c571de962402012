// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/registration/registrar.hpp>

#include <string>
#include <utility>
#include <vector>

namespace spherenet {

/// ("source_spheroids", 0.41), ... in pipeline order: the stages that ran (for printing and JSON).
std::vector<std::pair<std::string, double>> stage_time_list(const StageTimes& times);

/// The result as a JSON object: T_target_source (4x4 row-major array of rows), converged, trusted,
/// keypoint/correspondence/inlier counts, inlier_ratio, estimator (requested), estimator_used (whose
/// hypothesis won), estimator_fallback, the SC2 / MAC / Both / All verification counts, the cloud-level
/// verification's evidence when it ran ("verification": candidates that competed, the kept transform's surface
/// overlap (computed in every score mode), its mutual inliers, its support over the top-k candidates (-1: not
/// counted), whether it replaced the count's choice), ransac_iterations, icp_refined (+ fitness,
/// RMSE) and stage times in seconds. `extra` is inserted verbatim as additional members (e.g. "\"rre_deg\": 1.2"), may
/// be empty.
std::string to_json(const RegistrationResult& result, const std::string& extra = "");

}  // namespace spherenet
