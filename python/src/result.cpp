// SPDX-License-Identifier: BSD-3-Clause
// RegistrationResult -> spherenet.Result: every field Python sees is set in make_result, and nowhere else.
#include "bindings.hpp"

#include <spherenet/registration/result_json.hpp>

#include <pybind11/eigen.h>

namespace spherenet::python {
namespace {

py::dict timings(const StageTimes& times) {
  py::dict out;
  for (const auto& [name, seconds] : stage_time_list(times)) out[py::str(name)] = seconds;
  out["total"] = times.total();
  return out;
}

// The verify stage's surface overlap, where the overlap verification ran (street scale); None otherwise.
py::object overlap(const VerifyReport& v) {
  if (v.method != "overlap" || v.overlap < 0.0) return py::none();
  return py::float_(v.overlap);
}

}  // namespace

py::object make_result(const RegistrationResult& r, const RunSetup& setup, const std::string& json) {
  // The library's JSON (result_json.hpp) is the one spelling of the diagnostics: parsed, not restated.
  const py::dict document = py::module_::import("json").attr("loads")(json);
  py::dict f;
  // ---- RESULT FIELDS: add a RegistrationResult field here (and in _result.py's annotations).
  f["T_target_source"] = py::cast(Eigen::Matrix4d(r.T_target_source));
  f["converged"] = r.converged;
  f["trusted"] = r.trusted;
  f["confidence"] = r.confidence;
  f["inliers"] = r.num_inliers;
  f["correspondences"] = r.num_correspondences;
  f["inlier_ratio"] = r.inlier_ratio;
  f["overlap"] = overlap(r.diagnostics.verification);
  f["icp_refined"] = r.icp_refined;
  f["source_offset"] = py::cast(Eigen::Vector3d(r.source_offset));
  f["target_offset"] = py::cast(Eigen::Vector3d(r.target_offset));
  f["radius"] = setup.scale.radius;
  f["scale_reason"] = setup.scale.reason;
  f["inlier_threshold"] = setup.config.ransac.inlier_threshold;
  f["timings"] = timings(r.times);
  f["diagnostics"] = document["diagnostics"];
  f["json"] = json;
  // ---- end of the result fields
  return py::module_::import("spherenet._result").attr("Result")(f);
}

}  // namespace spherenet::python
