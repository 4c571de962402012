// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/corroboration.hpp>
#include <spherenet/multiway/graph_components.hpp>

#include <algorithm>
#include <map>
#include <utility>

namespace spherenet {
namespace {

using PoseList = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

// To enter, an edge must agree within this share of the consistency bounds, which a kept edge must stay
// within: at the full bounds a 200-scan synthetic sequence took in an edge 9.9 deg and 0.48 m off, which then
// stays beside the right edges around it.
constexpr double kAgreement = 0.5;

// The connected parts of the kept edges: an id per scan (a scan no kept edge touches is a part of its own)
// and each scan's pose in its part's frame.
struct Parts {
  std::vector<int> id;
  PoseList pose;
};

Parts current_parts(int num_scans, const std::vector<GraphEdge>& edges) {
  const std::vector<int> component = kept_components(num_scans, edges);
  Parts parts;
  parts.id.resize(num_scans);
  for (int s = 0; s < num_scans; ++s) parts.id[s] = component[s] >= 0 ? component[s] : num_scans + s;
  parts.pose = spanning_tree_poses(num_scans, edges, component);
  return parts;
}

struct Bounds {
  double rotation_deg;
  double translation;
};

bool within(const GraphEdge& e, const Eigen::Matrix4d& T_i, const Eigen::Matrix4d& T_j, const Bounds& bounds) {
  const EdgeResidual r = edge_residual(e, T_i, T_j);
  return r.rotation_deg <= bounds.rotation_deg && r.translation <= bounds.translation;
}

void keep(GraphEdge& e) {
  e.status = EdgeStatus::Kept;
  e.corroborated = true;
  e.reason.clear();
}

// Candidates inside one part that agree with its poses close a cycle with its kept edges.
int keep_closing_edges(std::vector<GraphEdge>& edges, const std::vector<int>& candidates, const Parts& parts,
                       const Bounds& bounds) {
  int kept = 0;
  for (int k : candidates) {
    GraphEdge& e = edges[k];
    if (parts.id[e.i] != parts.id[e.j] || !within(e, parts.pose[e.i], parts.pose[e.j], bounds)) continue;
    keep(e);
    ++kept;
  }
  return kept;
}

// T_a_b: where edge e puts part b (the part of its other scan) in the frame of part a.
Eigen::Matrix4d placement(const GraphEdge& e, const Parts& parts, int part_a) {
  if (parts.id[e.i] == part_a) return parts.pose[e.i] * e.T_i_j * parts.pose[e.j].inverse();
  return parts.pose[e.j] * e.T_i_j.inverse() * parts.pose[e.i].inverse();
}

// The candidates of one pair of parts (a, b) that agree with placing b at T_a_b.
std::vector<int> agreeing(const std::vector<GraphEdge>& edges, const std::vector<int>& group, const Parts& parts,
                          int part_a, const Eigen::Matrix4d& T_a_b, const Bounds& bounds) {
  const auto in_a = [&](int s) -> Eigen::Matrix4d {
    return parts.id[s] == part_a ? parts.pose[s] : Eigen::Matrix4d(T_a_b * parts.pose[s]);
  };
  std::vector<int> out;
  for (int k : group)
    if (within(edges[k], in_a(edges[k].i), in_a(edges[k].j), bounds)) out.push_back(k);
  return out;
}

bool disjoint(const std::vector<int>& a, const std::vector<int>& b) {
  return std::none_of(a.begin(), a.end(), [&](int k) { return std::find(b.begin(), b.end(), k) != b.end(); });
}

// The best supported placement of one pair of parts: its edges, or none where fewer than two agree or a
// rival placement has more than half as many.
std::vector<int> supported_join(const std::vector<GraphEdge>& edges, const std::vector<int>& group, const Parts& parts,
                                const Bounds& bounds) {
  const int part_a = parts.id[edges[group.front()].i];
  std::vector<std::vector<int>> clusters;
  clusters.reserve(group.size());
  for (int k : group)
    clusters.push_back(agreeing(edges, group, parts, part_a, placement(edges[k], parts, part_a), bounds));
  const auto best = std::max_element(clusters.begin(), clusters.end(),
                                     [](const auto& x, const auto& y) { return x.size() < y.size(); });
  std::size_t rival = 0;
  for (const auto& c : clusters)
    if (disjoint(c, *best)) rival = std::max(rival, c.size());
  if (best->size() < 2 || best->size() < 2 * rival) return {};
  return *best;
}

// Of all pairs of parts the candidates join, the best supported join (most agreeing edges; ties: the pair
// of parts met first).
std::vector<int> best_join(const std::vector<GraphEdge>& edges, const std::vector<int>& candidates, const Parts& parts,
                           const Bounds& bounds) {
  std::map<std::pair<int, int>, std::vector<int>> groups;
  for (int k : candidates) {
    const int a = parts.id[edges[k].i], b = parts.id[edges[k].j];
    if (a != b) groups[{std::min(a, b), std::max(a, b)}].push_back(k);
  }
  std::vector<int> best;
  for (const auto& [parts_ab, group] : groups) {
    std::vector<int> join = supported_join(edges, group, parts, bounds);
    if (join.size() > best.size()) best = std::move(join);
  }
  return best;
}

}  // namespace

int corroborate_edges(int num_scans, std::vector<GraphEdge>& edges, double radius, const PoseGraphConfig& config) {
  if (config.corroboration_confidence < 0.0) return 0;
  const Bounds bounds{kAgreement * config.max_rotation_deg, kAgreement * config.max_translation_radii * radius};
  const auto candidates_left = [&] {
    std::vector<int> out;
    for (std::size_t k = 0; k < edges.size(); ++k) {
      const GraphEdge& e = edges[k];
      if (e.status == EdgeStatus::Untrusted && e.converged && e.confidence >= config.corroboration_confidence &&
          e.num_inliers >= config.corroboration_min_inliers)
        out.push_back(static_cast<int>(k));
    }
    return out;
  };
  int kept = 0;
  for (;;) {
    const Parts parts = current_parts(num_scans, edges);
    const std::vector<int> candidates = candidates_left();
    if (const int closing = keep_closing_edges(edges, candidates, parts, bounds)) {
      kept += closing;  // the part's poses may change with them: look again
      continue;
    }
    const std::vector<int> join = best_join(edges, candidates, parts, bounds);
    if (join.empty()) return kept;
    for (int k : join) keep(edges[k]);
    kept += static_cast<int>(join.size());
  }
}

}  // namespace spherenet
