#include <spherenet/registration/result_json.hpp>

#include <iomanip>
#include <sstream>

namespace spherenet {

std::string to_json(const RegistrationResult& r, const std::string& extra) {
  std::ostringstream os;
  os << std::setprecision(10);
  os << "{\n  \"converged\": " << (r.converged ? "true" : "false") << ",\n";
  os << "  \"trusted\": " << (r.trusted ? "true" : "false") << ",\n";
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
  os << "  \"icp_refined\": " << (r.icp_refined ? "true" : "false") << ",\n";
  if (!extra.empty()) os << "  " << extra << ",\n";
  os << "  \"times_s\": {";
  for (std::size_t i = 0; i < r.times.size(); ++i)
    os << (i ? ", " : "") << "\"" << r.times[i].first << "\": " << r.times[i].second;
  os << "}\n}\n";
  return os.str();
}

}  // namespace spherenet
