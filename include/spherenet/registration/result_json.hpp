// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/registration/registrar.hpp>

#include <string>
#include <utility>
#include <vector>

namespace spherenet {

/// Version of the JSON layout to_json writes (docs/cli.md documents every field). Raised when a field changes
/// meaning or moves; adding a field keeps it.
constexpr int kResultSchemaVersion = 1;

/// ("source_spheroids", 0.41), ... in pipeline order: the stages that ran (for printing and JSON).
std::vector<std::pair<std::string, double>> stage_time_list(const StageTimes& times);

/// The result as a JSON object (schema_version, converged, trusted, T_target_source as 4 rows, counts, offsets,
/// times_s, and a "diagnostics" object with what the stages found). `extra`, if not empty, is a JSON object
/// whose members are added at the top level (e.g. {"rre_deg": 1.2}); InputError if it is not one.
std::string to_json(const RegistrationResult& result, const std::string& extra = "");

}  // namespace spherenet
