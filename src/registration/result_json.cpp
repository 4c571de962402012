// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/result_json.hpp>

#include <nlohmann/json.hpp>

#include <regex>

namespace spherenet {
namespace {

// Insertion order: the fields a user reads first come first.
using json = nlohmann::ordered_json;

json matrix_rows(const Eigen::Matrix4d& T) {
  json rows = json::array();
  for (int i = 0; i < 4; ++i) rows.push_back({T(i, 0), T(i, 1), T(i, 2), T(i, 3)});
  return rows;
}

json vector3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

json verification_json(const VerifyReport& v) {
  json out = {{"method", v.method}, {"candidates", v.candidates}, {"changed", v.changed}};
  if (v.method == "overlap") out["overlap"] = v.overlap;
  if (v.method == "free_space") out["free_space_share"] = v.free_space_share;
  return out;
}

// What the surfaces said (surface_evidence.hpp); null where it was not scored.
json surface_json(const SurfaceEvidence& e) {
  const auto scored = [](double v) { return v >= 0.0 ? json(v) : json(nullptr); };
  return {{"on", scored(e.on)},
          {"tight", scored(e.tight)},
          {"constraint", scored(e.constraint)},
          {"spread", scored(e.spread)},
          {"free_space_share", scored(e.free_space)}};
}

json diagnostics_json(const RegistrationResult& r) {
  const RegistrationDiagnostics& d = r.diagnostics;
  json out = {{"num_source_keypoints", d.num_source_keypoints},
              {"num_target_keypoints", d.num_target_keypoints},
              {"keypoint_rounds", d.keypoint_rounds},
              {"estimator", d.estimator_requested},
              {"estimator_used", d.estimator},
              {"estimator_fallback", d.estimator_fallback},
              {"ransac_iterations", d.estimate.ransac_iterations},
              {"trust",
               {{"confidence_threshold", d.confidence_threshold},
                {"inliers", d.trust.inliers},
                {"inlier_ratio", d.trust.inlier_ratio},
                {"spread_m", d.trust.spread},
                {"flatness", d.trust.flatness},
                {"rival_inliers", d.trust.rival_inliers},
                {"far_rival_inliers", d.trust.far_rival_inliers},
                {"surface", surface_json(d.trust.surface)}}},
              {"polished", d.polished}};
  if (d.estimator_requested == "mac")
    out["mac"] = {{"candidates", d.estimate.mac_candidates},
                  {"cliques", d.estimate.mac_cliques},
                  {"hypotheses", d.estimate.mac_hypotheses}};
  if (!d.verification.method.empty()) out["verification"] = verification_json(d.verification);
  if (r.icp_refined) out["icp"] = {{"fitness_m2", d.icp_fitness}, {"rmse_m", d.icp_rmse}};
  return out;
}

// An array of numbers (a matrix row, an offset) on one line, as people write matrices.
std::string compact_number_arrays(const std::string& text) {
  static const std::regex innermost(R"(\[([^\[\]{}"]*)\])");
  static const std::regex space_run(R"(\s+)"), outer_space(R"(^ | $)");
  std::string out;
  auto begin = std::sregex_iterator(text.begin(), text.end(), innermost);
  std::size_t last = 0;
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    out.append(text, last, static_cast<std::size_t>(it->position()) - last);
    std::string inner = (*it)[1].str();
    inner = std::regex_replace(inner, space_run, " ");
    out += "[" + std::regex_replace(inner, outer_space, "") + "]";
    last = static_cast<std::size_t>(it->position() + it->length());
  }
  out.append(text, last, std::string::npos);
  return out;
}

}  // namespace

std::vector<std::pair<std::string, double>> stage_time_list(const StageTimes& t) {
  std::vector<std::pair<std::string, double>> out;
  const auto add_features = [&out](const std::string& side, const FeatureTimes& f) {
    for (const auto& [name, seconds] : {std::pair<const char*, double>{"downsample", f.downsample},
                                        {"keypoints", f.keypoints},
                                        {"fpfh", f.fpfh},
                                        {"spheroids", f.spheroids},
                                        {"network", f.network}})
      if (seconds > 0.0) out.emplace_back(side + "_" + name, seconds);
  };
  add_features("source", t.source);
  add_features("target", t.target);
  out.emplace_back("matching", t.matching);
  out.emplace_back("ransac", t.ransac);
  if (t.mac > 0.0) out.emplace_back("mac", t.mac);
  if (t.verify > 0.0) out.emplace_back("verify", t.verify);
  if (t.icp > 0.0) out.emplace_back("icp", t.icp);
  return out;
}

std::string to_json(const RegistrationResult& r, const std::string& extra) {
  json out = {{"schema_version", kResultSchemaVersion},
              {"converged", r.converged},
              {"trusted", r.trusted},
              {"confidence", r.confidence},
              {"T_target_source", matrix_rows(r.T_target_source)},
              {"num_correspondences", r.num_correspondences},
              {"num_inliers", r.num_inliers},
              {"inlier_ratio", r.inlier_ratio},
              {"icp_refined", r.icp_refined}};
  if (!r.source_offset.isZero() || !r.target_offset.isZero()) {
    out["source_offset"] = vector3(r.source_offset);
    out["target_offset"] = vector3(r.target_offset);
  }
  if (!extra.empty()) {
    const json more = json::parse(extra, nullptr, false);  // no exceptions: a bad text is is_discarded()
    if (!more.is_object()) throw InputError("to_json: the extra members are not a JSON object");
    out.update(more);
  }
  json times = json::object();
  for (const auto& [name, seconds] : stage_time_list(r.times)) times[name] = seconds;
  out["times_s"] = times;
  out["diagnostics"] = diagnostics_json(r);
  return compact_number_arrays(out.dump(2)) + "\n";
}

}  // namespace spherenet
