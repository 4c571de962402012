// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/multiway/edge_refinement.hpp>
#include <spherenet/multiway/graph_components.hpp>
#include <spherenet/points/cell_index.hpp>
#include <spherenet/points/local_normal.hpp>
#include <spherenet/points/voxel_grid.hpp>
#include <spherenet/registration/registrar.hpp>

#include <algorithm>
#include <cmath>
#include <memory>

namespace spherenet {
namespace {

// Normals from the neighbours within this many ICP voxels (as the ICP's own), from at least this many.
constexpr float kNormalVoxels = 2.5f;
constexpr std::size_t kMinNormalPoints = 5;

// The overlap of scan j (moved by T_local into scan i's recentred frame) with scan i: its points within the
// trust distance of scan i, their centroid and their point-to-plane information in scan i's original frame.
struct Overlap {
  int points = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Matrix6d information = Matrix6d::Zero();
};

Overlap dense_overlap(const RefinementScan& scan_i, const CellIndex& index_i, const RefinementScan& scan_j,
                      const Eigen::Matrix4d& T_local, float trust_distance, float normal_radius) {
  const Eigen::Matrix3f R = T_local.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T_local.topRightCorner<3, 1>().cast<float>();
  const float query = std::max(trust_distance, normal_radius);
  Overlap o;
  std::vector<int> ids;
  std::vector<float> d2;
  for (const Point& s : scan_j.points) {
    const Point p = R * s + t;
    index_i.ball(p, query, ids, d2);
    if (d2.empty() || *std::min_element(d2.begin(), d2.end()) > trust_distance * trust_distance) continue;
    Eigen::Vector3d n;
    if (!fit_normal(index_i, ids, d2, normal_radius, kMinNormalPoints, n)) continue;
    // A small error (w, v) moves q by w x q + v; along the normal that is (q x n) . w + n . v.
    const Eigen::Vector3d q = scan_i.offset + p.cast<double>();
    Eigen::Matrix<double, 6, 1> J;
    J << q.cross(n), n;
    o.information.noalias() += J * J.transpose();
    o.centroid += q;
    ++o.points;
  }
  if (o.points > 0) o.centroid /= o.points;
  o.information /= static_cast<double>(trust_distance) * trust_distance;
  return o;
}

bool refinable(const GraphEdge& e, const GraphSolution& solution) {
  return e.status == EdgeStatus::Kept && solution.component[e.i] >= 0 &&
         solution.component[e.i] == solution.component[e.j];
}

}  // namespace

RefinementScan refinement_scan(const PointsD& points, const IcpConfig& icp) {
  const Eigen::Vector3d offset = recentring_offset(points);
  Points down = voxel_downsample(to_float(points, offset), icp.voxel_size);
  IcpCloud prepared(down, icp);
  return {offset, std::move(down), std::move(prepared)};
}

int refine_edges(const std::vector<RefinementScan>& scans, const GraphSolution& solution, std::vector<GraphEdge>& edges,
                 double radius, double trust_distance, const IcpConfig& icp, const PoseGraphConfig& config) {
  const float normal_radius = kNormalVoxels * icp.voxel_size;
  const int min_points = static_cast<int>(std::ceil(M_PI * radius * radius / (icp.voxel_size * icp.voxel_size)));
  std::vector<std::unique_ptr<CellIndex>> index(scans.size());
  int refined = 0;
  for (GraphEdge& e : edges) {
    if (!refinable(e, solution) || scans[e.i].points.empty() || scans[e.j].points.empty()) continue;
    const Eigen::Matrix4d& T_i = solution.T_anchor_scan[e.i];
    const Eigen::Matrix4d& T_j = solution.T_anchor_scan[e.j];
    // In the recentred frames (local = original - offset): the frame change of in_original_frames, backwards.
    const Eigen::Matrix4d from_graph = in_original_frames(T_i.inverse() * T_j, -scans[e.j].offset, -scans[e.i].offset);
    const IcpResult r = refine_icp(scans[e.j].icp, scans[e.i].icp, from_graph, icp);
    if (!r.converged) continue;
    if (!index[e.i]) index[e.i] = std::make_unique<CellIndex>(scans[e.i].points, normal_radius);
    const Overlap o = dense_overlap(scans[e.i], *index[e.i], scans[e.j], r.T_target_source,
                                    static_cast<float>(trust_distance), normal_radius);
    if (o.points < min_points) continue;
    GraphEdge refined_edge = e;
    refined_edge.T_i_j = in_original_frames(r.T_target_source, scans[e.j].offset, scans[e.i].offset);
    refined_edge.inlier_centroid = o.centroid;
    const EdgeResidual moved = edge_residual(refined_edge, T_i, T_j);
    if (moved.rotation_deg > config.max_rotation_deg || moved.translation > config.max_translation_radii * radius)
      continue;
    refined_edge.information = o.information;
    refined_edge.refined = true;
    refined_edge.refined_points = o.points;
    e = refined_edge;
    ++refined;
  }
  return refined;
}

}  // namespace spherenet
