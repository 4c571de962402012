// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/corroboration.hpp>
#include <spherenet/multiway/graph_components.hpp>
#include <spherenet/multiway/pose_graph.hpp>

#include "multiway/ceres_graph.hpp"

#include <algorithm>
#include <cstdio>

namespace spherenet {
namespace {

// Each component's lowest scan: the frame its poses are in.
std::vector<int> component_anchors(const std::vector<int>& component) {
  std::vector<int> anchor;
  for (int s = 0; s < static_cast<int>(component.size()); ++s) {
    const int c = component[s];
    if (c < 0) continue;
    if (c >= static_cast<int>(anchor.size())) anchor.resize(c + 1, -1);
    if (anchor[c] < 0) anchor[c] = s;
  }
  return anchor;
}

// The kept edge that breaks a bound by the largest factor; -1 when none does.
int worst_violation(const std::vector<GraphEdge>& edges, const PoseList& poses, double max_translation,
                    const PoseGraphConfig& config) {
  int worst = -1;
  double worst_factor = 1.0;
  for (std::size_t k = 0; k < edges.size(); ++k) {
    if (edges[k].status != EdgeStatus::Kept) continue;
    const EdgeResidual r = edge_residual(edges[k], poses[edges[k].i], poses[edges[k].j]);
    const double factor = std::max(r.rotation_deg / config.max_rotation_deg, r.translation / max_translation);
    if (factor > worst_factor) {
      worst_factor = factor;
      worst = static_cast<int>(k);
    }
  }
  return worst;
}

std::string inconsistency_reason(const EdgeResidual& r, double max_translation, const PoseGraphConfig& config) {
  char text[200];
  std::snprintf(text, sizeof(text),
                "disagrees with the poses the other edges give: %.2f deg (bound %.2f), %.3f m at its inliers "
                "(bound %.3f m)",
                r.rotation_deg, config.max_rotation_deg, r.translation, max_translation);
  return text;
}

void initial_status(std::vector<GraphEdge>& edges) {
  for (GraphEdge& e : edges) {
    e.status = !e.converged ? EdgeStatus::NotConverged : e.trusted ? EdgeStatus::Kept : EdgeStatus::Untrusted;
    e.reason = !e.converged ? "no transform" : e.trusted ? "" : "not trusted by the pairwise verdict";
  }
}

}  // namespace

std::string to_string(EdgeStatus status) {
  switch (status) {
    case EdgeStatus::Kept: return "kept";
    case EdgeStatus::NotConverged: return "not_converged";
    case EdgeStatus::Untrusted: return "untrusted";
    case EdgeStatus::Inconsistent: return "inconsistent";
  }
  return "unknown";
}

GraphSolution solve_pose_graph(int num_scans, std::vector<GraphEdge> edges, double radius,
                               const PoseGraphConfig& config) {
  initial_status(edges);
  corroborate_edges(num_scans, edges, radius, config);
  return optimise_graph(num_scans, std::move(edges), radius, config);
}

GraphSolution optimise_graph(int num_scans, std::vector<GraphEdge> edges, double radius,
                             const PoseGraphConfig& config) {
  GraphSolution s;
  const double max_translation = config.max_translation_radii * radius;
  PoseList poses;
  // Drop the worst offender, then start again from the spanning tree: a wrong edge bends the poses around
  // it, so the others are judged only once it is gone.
  for (;;) {
    s.component = kept_components(num_scans, edges);
    s.anchor = component_anchors(s.component);
    poses = spanning_tree_poses(num_scans, edges, s.component);
    optimise_poses(edges, s.anchor, config, poses);
    ++s.optimisations;
    const int worst = worst_violation(edges, poses, max_translation, config);
    if (worst < 0) break;
    GraphEdge& e = edges[worst];
    e.status = EdgeStatus::Inconsistent;
    e.reason = inconsistency_reason(edge_residual(e, poses[e.i], poses[e.j]), max_translation, config);
  }
  for (GraphEdge& e : edges) {
    if (s.component[e.i] < 0 || s.component[e.i] != s.component[e.j] || !e.converged) continue;
    const EdgeResidual r = edge_residual(e, poses[e.i], poses[e.j]);
    e.residual_rotation_deg = r.rotation_deg;
    e.residual_translation = r.translation;
  }
  s.T_anchor_scan = std::move(poses);
  s.edges = std::move(edges);
  return s;
}

}  // namespace spherenet
