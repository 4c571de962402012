// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/scene_io.hpp>

#include <nlohmann/json.hpp>

#include <iomanip>
#include <sstream>

namespace spherenet {
namespace {

using nlohmann::json;

template <typename Matrix>
json rows_of(const Matrix& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

template <typename Matrix>
json column_major(const Matrix& m) {
  json values = json::array();
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r) values.push_back(m(r, c));
  return values;
}

template <typename Matrix>
Matrix from_rows(const json& rows) {
  Matrix m;
  if (!rows.is_array() || rows.size() != static_cast<std::size_t>(m.rows())) throw std::runtime_error("matrix rows");
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    if (rows[r].size() != static_cast<std::size_t>(m.cols())) throw std::runtime_error("matrix columns");
    for (Eigen::Index c = 0; c < m.cols(); ++c) m(r, c) = rows[r][c].get<double>();
  }
  return m;
}

json edge_json(const GraphEdge& e) {
  return {{"i", e.i},
          {"j", e.j},
          {"T_i_j", rows_of(e.T_i_j)},
          {"information", rows_of(e.information)},
          {"converged", e.converged},
          {"trusted", e.trusted},
          {"confidence", e.confidence},
          {"num_inliers", e.num_inliers},
          {"inlier_ratio", e.inlier_ratio},
          {"overlap", e.overlap},
          {"inlier_centroid", {e.inlier_centroid.x(), e.inlier_centroid.y(), e.inlier_centroid.z()}},
          {"status", to_string(e.status)},
          {"corroborated", e.corroborated},
          {"refined", e.refined},
          {"refined_points", e.refined_points},
          {"reason", e.reason},
          {"residual_rotation_deg", e.residual_rotation_deg},
          {"residual_translation_m", e.residual_translation}};
}

GraphEdge edge_of(const json& j) {
  GraphEdge e;
  e.i = j.at("i").get<int>();
  e.j = j.at("j").get<int>();
  e.T_i_j = from_rows<Eigen::Matrix4d>(j.at("T_i_j"));
  e.information = from_rows<Matrix6d>(j.at("information"));
  e.converged = j.at("converged").get<bool>();
  e.trusted = j.at("trusted").get<bool>();
  e.confidence = j.at("confidence").get<double>();
  e.num_inliers = j.at("num_inliers").get<int>();
  e.inlier_ratio = j.at("inlier_ratio").get<double>();
  e.overlap = j.at("overlap").get<double>();
  const json& c = j.at("inlier_centroid");
  e.inlier_centroid = {c.at(0).get<double>(), c.at(1).get<double>(), c.at(2).get<double>()};
  return e;
}

// The map's scans (component 0) in scan order: what the trajectory files list.
std::vector<int> map_scans(const SceneResult& result) {
  std::vector<int> scans;
  for (std::size_t s = 0; s < result.scans.size(); ++s)
    if (result.scans[s].component == 0) scans.push_back(static_cast<int>(s));
  return scans;
}

std::ostringstream fixed_stream() {
  std::ostringstream os;
  os << std::setprecision(17);
  return os;
}

}  // namespace

std::string poses_json(const SceneResult& result) {
  json scans = json::array();
  for (const ScanPose& p : result.scans)
    scans.push_back({{"file", p.name},
                     {"registered", p.registered},
                     {"component", p.component},
                     {"T_map_scan", rows_of(p.T_map_scan)}});
  json edges = json::array();
  for (const GraphEdge& e : result.edges) edges.push_back(edge_json(e));
  const json out = {{"radius_m", result.radius},
                    {"optimisations", result.optimisations},
                    {"pairs_tried", result.edges.size()},
                    {"scans", scans},
                    {"edges", edges}};
  return out.dump(1) + "\n";
}

std::string trajectory_log(const SceneResult& result) {
  const std::vector<int> scans = map_scans(result);
  std::ostringstream os = fixed_stream();
  for (int s : scans) {
    os << s << " " << s << " " << result.scans.size() << "\n";
    const Eigen::Matrix4d& T = result.scans[s].T_map_scan;
    for (int r = 0; r < 4; ++r) os << T(r, 0) << " " << T(r, 1) << " " << T(r, 2) << " " << T(r, 3) << "\n";
  }
  return os.str();
}

std::string kitti_poses(const SceneResult& result) {
  std::ostringstream os = fixed_stream();
  for (int s : map_scans(result)) {
    const Eigen::Matrix4d& T = result.scans[s].T_map_scan;
    for (int k = 0; k < 12; ++k) os << T(k / 4, k % 4) << (k == 11 ? "\n" : " ");
  }
  return os.str();
}

std::string g2o_graph(const SceneResult& result) {
  std::ostringstream os = fixed_stream();
  const auto pose_text = [&](const Eigen::Matrix4d& T) {
    const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
    os << T(0, 3) << " " << T(1, 3) << " " << T(2, 3) << " " << q.x() << " " << q.y() << " " << q.z() << " " << q.w();
  };
  for (int s : map_scans(result)) {
    os << "VERTEX_SE3:QUAT " << s << " ";
    pose_text(result.scans[s].T_map_scan);
    os << "\n";
  }
  for (const GraphEdge& e : result.edges) {
    if (e.status != EdgeStatus::Kept || result.scans[e.i].component != 0) continue;
    os << "EDGE_SE3:QUAT " << e.i << " " << e.j << " ";
    pose_text(e.T_i_j);
    // g2o orders the error (translation, rotation); ours is (rotation, translation).
    Matrix6d info;
    info << e.information.bottomRightCorner<3, 3>(), e.information.bottomLeftCorner<3, 3>(),
        e.information.topRightCorner<3, 3>(), e.information.topLeftCorner<3, 3>();
    for (int r = 0; r < 6; ++r)
      for (int c = r; c < 6; ++c) os << " " << info(r, c);
    os << "\n";
  }
  return os.str();
}

std::string open3d_pose_graph(const SceneResult& result) {
  json nodes = json::array(), edges = json::array();
  for (const ScanPose& p : result.scans)
    nodes.push_back({{"class_name", "PoseGraphNode"},
                     {"version_major", 1},
                     {"version_minor", 0},
                     {"pose", column_major(p.T_map_scan)}});
  for (const GraphEdge& e : result.edges) {
    // The edges that entered the graph; a dropped one with confidence 0, which Open3D's optimiser ignores.
    if (e.status != EdgeStatus::Kept && e.status != EdgeStatus::Inconsistent) continue;
    edges.push_back({{"class_name", "PoseGraphEdge"},
                     {"version_major", 1},
                     {"version_minor", 0},
                     {"source_node_id", e.j},
                     {"target_node_id", e.i},
                     {"transformation", column_major(e.T_i_j)},
                     {"information", column_major(e.information)},
                     {"uncertain", std::abs(e.i - e.j) != 1},  // Open3D's convention: loop closures are uncertain
                     {"confidence", e.status == EdgeStatus::Kept ? 1.0 : 0.0}});
  }
  const json out = {
      {"class_name", "PoseGraph"}, {"version_major", 1}, {"version_minor", 0}, {"nodes", nodes}, {"edges", edges}};
  return out.dump(1) + "\n";
}

std::string edge_file_json(const EdgeFile& file) {
  json edges = json::array();
  for (const GraphEdge& e : file.edges) edges.push_back(edge_json(e));
  return json{{"scans", file.scans}, {"settings", file.settings}, {"pairs_total", file.pairs_total}, {"edges", edges}}
             .dump() +
         "\n";
}

EdgeFile parse_edge_file(const std::string& text, const std::string& what) {
  try {
    const json j = json::parse(text);
    EdgeFile file;
    file.scans = j.at("scans").get<std::vector<std::string>>();
    file.settings = j.at("settings").get<std::string>();
    file.pairs_total = j.at("pairs_total").get<std::size_t>();
    for (const json& e : j.at("edges")) file.edges.push_back(edge_of(e));
    return file;
  } catch (const std::exception& e) {
    throw InputError(what + ": not an edge file of spherenet_multiway (" + e.what() + ")");
  }
}

}  // namespace spherenet
