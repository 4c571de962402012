#pragma once
#include <spherenet/registration/registrar.hpp>

#include <string>

namespace spherenet {

/// The result as a JSON object: T_target_source (4x4 row-major array of rows), converged, trusted,
/// keypoint/correspondence/inlier counts, inlier_ratio, icp_refined and stage times in seconds.
/// `extra` is inserted verbatim as additional members (e.g. "\"rre_deg\": 1.2"), may be empty.
std::string to_json(const RegistrationResult& result, const std::string& extra = "");

}  // namespace spherenet
