// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/result_json.hpp>

#include <iomanip>
#include <sstream>

namespace spherenet {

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
  if (t.sc2 > 0.0) out.emplace_back("sc2", t.sc2);
  if (t.mac > 0.0) out.emplace_back("mac", t.mac);
  if (t.verify > 0.0) out.emplace_back("verify", t.verify);
  if (t.icp > 0.0) out.emplace_back("icp", t.icp);
  return out;
}

std::string to_json(const RegistrationResult& r, const std::string& extra) {
  std::ostringstream os;
  os << std::setprecision(10);
  os << "{\n  \"converged\": " << (r.converged ? "true" : "false") << ",\n";
  os << "  \"trusted\": " << (r.trusted ? "true" : "false") << ",\n";
  os << "  \"trust_inliers\": " << r.trust_inliers << ",\n";
  os << "  \"trust_inlier_ratio\": " << r.trust_inlier_ratio << ",\n";
  os << "  \"inlier_spread\": " << r.inlier_spread << ",\n";
  os << "  \"T_target_source\": [";
  for (int i = 0; i < 4; ++i) {
    os << (i ? ", " : "") << "[";
    for (int j = 0; j < 4; ++j) os << (j ? ", " : "") << r.T_target_source(i, j);
    os << "]";
  }
  os << "],\n";
  os << "  \"num_source_keypoints\": " << r.num_source_keypoints << ",\n";
  os << "  \"num_target_keypoints\": " << r.num_target_keypoints << ",\n";
  os << "  \"num_correspondences\": " << r.num_correspondences << ",\n";
  os << "  \"num_inliers\": " << r.num_inliers << ",\n";
  os << "  \"inlier_ratio\": " << r.inlier_ratio << ",\n";
  if (!r.source_offset.isZero() || !r.target_offset.isZero())
    os << "  \"source_offset\": [" << r.source_offset.x() << ", " << r.source_offset.y() << ", " << r.source_offset.z()
       << "],\n  \"target_offset\": [" << r.target_offset.x() << ", " << r.target_offset.y() << ", "
       << r.target_offset.z() << "],\n";
  os << "  \"estimator\": \"" << to_string(r.estimator_requested) << "\",\n";
  os << "  \"estimator_used\": \"" << to_string(r.estimator) << "\",\n";
  os << "  \"estimator_fallback\": " << (r.estimator_fallback ? "true" : "false") << ",\n";
  const EstimatorKind k = r.estimator_requested;
  if (k == EstimatorKind::Sc2 || k == EstimatorKind::Both || k == EstimatorKind::All)
    os << "  \"sc2_candidates\": " << r.sc2_candidates << ",\n  \"sc2_hypotheses\": " << r.sc2_hypotheses
       << ",\n  \"sc2_verified_inliers\": " << r.sc2_verified_inliers << ",\n";
  if (k == EstimatorKind::Mac || k == EstimatorKind::All)
    os << "  \"mac_candidates\": " << r.mac_candidates << ",\n  \"mac_cliques\": " << r.mac_cliques
       << ",\n  \"mac_hypotheses\": " << r.mac_hypotheses << ",\n  \"mac_verified_inliers\": " << r.mac_verified_inliers
       << ",\n";
  if (k == EstimatorKind::Both || k == EstimatorKind::All)
    os << "  \"ransac_verified_inliers\": " << r.ransac_verified_inliers << ",\n";
  // Cloud-level verification's evidence for the kept transform (only when it ran).
  if (r.verify_candidates > 0)
    os << "  \"verification\": {\"candidates\": " << r.verify_candidates << ", \"overlap\": " << r.verify_overlap
       << ", \"inliers\": " << r.num_inliers << ", \"support\": " << r.verify_support
       << ", \"changed\": " << (r.verify_changed ? "true" : "false") << "},\n";
  if (r.free_space_candidates > 0)
    os << "  \"free_space\": {\"candidates\": " << r.free_space_candidates << ", \"share\": " << r.free_space_share
       << ", \"changed\": " << (r.free_space_changed ? "true" : "false") << "},\n";
  os << "  \"ransac_iterations\": " << r.ransac_iterations << ",\n";
  os << "  \"polished\": " << (r.polished ? "true" : "false") << ",\n";
  os << "  \"icp_refined\": " << (r.icp_refined ? "true" : "false") << ",\n";
  if (r.icp_refined) os << "  \"icp_fitness\": " << r.icp_fitness << ",\n  \"icp_rmse\": " << r.icp_rmse << ",\n";
  if (!extra.empty()) os << "  " << extra << ",\n";
  os << "  \"times_s\": {";
  const char* sep = "";
  for (const auto& [name, seconds] : stage_time_list(r.times)) {
    os << sep << "\"" << name << "\": " << seconds;
    sep = ", ";
  }
  os << "}\n}\n";
  return os.str();
}

}  // namespace spherenet
