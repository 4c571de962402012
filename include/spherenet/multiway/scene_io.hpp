// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The text outputs of a multiway run, and the edge files a sharded run's parts hand to the merge.
//   poses.json      scans (file, registered, component, T_map_scan as 4 rows) and every edge tried
//   trajectory.log  the map's scans in the 3DMatch / Redwood .log layout ("i i N", then 4 rows)
//   poses_kitti.txt the map's scans, 3 x 4 row-major per line (the scan index is poses.json's order)
//   pose_graph.g2o  VERTEX_SE3:QUAT per map scan, EDGE_SE3:QUAT per kept edge (upper-triangular information)
//   pose_graph.json Open3D's PoseGraph (matrices column-major; edge source = j, target = i, as Open3D's
//                   transformation maps source into target)
#include <spherenet/multiway/scene_registrar.hpp>

#include <string>
#include <vector>

namespace spherenet {

std::string poses_json(const SceneResult& result);
std::string trajectory_log(const SceneResult& result);
std::string kitti_poses(const SceneResult& result);
std::string g2o_graph(const SceneResult& result);
std::string open3d_pose_graph(const SceneResult& result);

/// The pairwise results of some pairs, exactly (doubles print as their shortest round-trip text), with the
/// scan names and the settings text they were made under, so that a merge can refuse parts of another run.
struct EdgeFile {
  std::vector<std::string> scans;
  std::string settings;
  std::size_t pairs_total = 0;  ///< pairs of the whole run (all parts together)
  std::vector<GraphEdge> edges;
};
std::string edge_file_json(const EdgeFile& file);
/// Parses edge_file_json's output; InputError naming `what` for anything else.
EdgeFile parse_edge_file(const std::string& text, const std::string& what);

}  // namespace spherenet
