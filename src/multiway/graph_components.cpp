// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/graph_components.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <tuple>

namespace spherenet {
namespace {

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

}  // namespace

std::vector<int> kept_components(int num_scans, const std::vector<GraphEdge>& edges) {
  std::vector<int> parent(num_scans);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<bool> touched(num_scans, false);
  for (const GraphEdge& e : edges) {
    if (e.status != EdgeStatus::Kept) continue;
    touched[e.i] = touched[e.j] = true;
    const int a = find_root(parent, e.i), b = find_root(parent, e.j);
    parent[std::max(a, b)] = std::min(a, b);  // the root stays the lowest scan
  }
  std::vector<int> size(num_scans, 0);
  for (int s = 0; s < num_scans; ++s)
    if (touched[s]) ++size[find_root(parent, s)];
  std::vector<int> roots;
  for (int s = 0; s < num_scans; ++s)
    if (size[s] > 0) roots.push_back(s);
  // Largest first; among equals the lowest root (= lowest scan) first.
  std::stable_sort(roots.begin(), roots.end(), [&](int a, int b) { return size[a] > size[b]; });
  std::vector<int> id_of_root(num_scans, -1);
  for (std::size_t k = 0; k < roots.size(); ++k) id_of_root[roots[k]] = static_cast<int>(k);
  std::vector<int> component(num_scans, -1);
  for (int s = 0; s < num_scans; ++s)
    if (touched[s]) component[s] = id_of_root[find_root(parent, s)];
  return component;
}

std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> spanning_tree_poses(
    int num_scans, const std::vector<GraphEdge>& edges, const std::vector<int>& component) {
  std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> pose(num_scans, Eigen::Matrix4d::Identity());
  std::vector<std::vector<int>> incident(num_scans);
  for (std::size_t k = 0; k < edges.size(); ++k)
    if (edges[k].status == EdgeStatus::Kept) {
      incident[edges[k].i].push_back(static_cast<int>(k));
      incident[edges[k].j].push_back(static_cast<int>(k));
    }
  std::vector<bool> placed(num_scans, false);
  // (confidence, -edge index): the most confident edge first, ties by input order, so the tree is fixed.
  using Entry = std::tuple<double, int, int>;  // confidence, -edge, scan it reaches from
  for (int root = 0; root < num_scans; ++root) {
    if (component[root] < 0 || placed[root]) continue;  // roots are met lowest scan first
    std::priority_queue<Entry> queue;
    const auto place = [&](int s) {
      placed[s] = true;
      for (int k : incident[s]) queue.emplace(edges[k].confidence, -k, s);
    };
    place(root);
    while (!queue.empty()) {
      const auto [confidence, negative_k, from] = queue.top();
      queue.pop();
      const GraphEdge& e = edges[-negative_k];
      const int to = e.i == from ? e.j : e.i;
      if (placed[to]) continue;
      // T_map_j = T_map_i T_i_j; T_map_i = T_map_j T_i_j^-1.
      pose[to] = e.i == from ? Eigen::Matrix4d(pose[from] * e.T_i_j) : Eigen::Matrix4d(pose[from] * e.T_i_j.inverse());
      place(to);
    }
  }
  return pose;
}

EdgeResidual edge_residual(const GraphEdge& edge, const Eigen::Matrix4d& T_map_i, const Eigen::Matrix4d& T_map_j) {
  // D = T_i_j^-1 (T_map_i^-1 T_map_j) in scan j's frame; the centroid is moved in scan i's frame by the
  // difference of the two maps of j into i.
  const Eigen::Matrix4d predicted = T_map_i.inverse() * T_map_j;
  const Eigen::Matrix3d D = edge.T_i_j.topLeftCorner<3, 3>().transpose() * predicted.topLeftCorner<3, 3>();
  const double cos_angle = std::clamp((D.trace() - 1.0) / 2.0, -1.0, 1.0);
  const Eigen::Vector4d c = edge.inlier_centroid.homogeneous();
  const Eigen::Vector4d moved = predicted * edge.T_i_j.inverse() * c;
  return {std::acos(cos_angle) * 180.0 / M_PI, (moved - c).head<3>().norm()};
}

}  // namespace spherenet
