// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/synth/overlap.hpp>

#include "voxel_hash.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

namespace spherenet::synth {

void OverlapConfig::validate() const {
  if (!(radius > 0 && radius < 1)) throw InputError("overlap radius must be in (0, 1) m");
  if (!(min_overlap > 0 && min_overlap <= match_overlap && match_overlap < 1))
    throw InputError("need 0 < min_overlap <= match_overlap < 1");
  if (max_samples < 100) throw InputError("max_samples must be >= 100");
  if (info_max_correspondences < 10) throw InputError("info_max_correspondences must be >= 10");
}

Matrix6d information_matrix(const Points& pts) {
  Matrix6d info = Matrix6d::Zero();
  for (const auto& pf : pts) {
    const Eigen::Vector3d p = pf.cast<double>();
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>().setIdentity();
    J.rightCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;  // -[p]x
    info.noalias() += J.transpose() * J;
  }
  return info;
}

namespace {

// Points bucketed in cells of the query radius: a neighbour lies in one of the 8 cells the radius ball touches.
class NeighbourGrid {
 public:
  NeighbourGrid(const Points& pts, double radius)
      : pts_(pts), inv_(static_cast<float>(1.0 / radius)), r2_(static_cast<float>(radius * radius)) {
    std::vector<std::pair<std::uint64_t, int>> keyed(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) keyed[i] = {voxel_key(pts[i], inv_), static_cast<int>(i)};
    std::sort(keyed.begin(), keyed.end());
    order_.resize(pts.size());
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      order_[i] = keyed[i].second;
      auto& range = cells_[keyed[i].first];
      if (range.second == 0) range.first = static_cast<int>(i);
      ++range.second;
    }
    for (const auto& p : pts) box_.extend(p);
  }
  bool has_neighbour(const Point& q) const {
    if ((q.array() < box_.lo.array() - 1.f / inv_).any() || (q.array() > box_.hi.array() + 1.f / inv_).any())
      return false;
    const Eigen::Vector3f s = q * inv_;
    int base[3], step[3];
    for (int a = 0; a < 3; ++a) {
      base[a] = static_cast<int>(std::floor(s[a]));
      step[a] = (s[a] - base[a]) < 0.5f ? -1 : 1;  // the other cell the ball reaches on this axis
    }
    for (int k = 0; k < 8; ++k) {
      const auto* range = cells_.find(voxel_key(base[0] + ((k & 1) ? step[0] : 0), base[1] + ((k & 2) ? step[1] : 0),
                                                base[2] + ((k & 4) ? step[2] : 0)));
      if (!range) continue;
      for (int i = range->first; i < range->first + range->second; ++i)
        if ((pts_[order_[i]] - q).squaredNorm() <= r2_) return true;
    }
    return false;
  }
  struct Box {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = Eigen::Vector3f::Constant(-1e30f);
    void extend(const Eigen::Vector3f& p) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  };
  const Box& box() const { return box_; }

 private:
  const Points& pts_;
  float inv_, r2_;
  std::vector<int> order_;
  VoxelMap<std::pair<int, int>> cells_;
  Box box_;
};

Points strided(const Points& pts, std::size_t max_n) {
  if (pts.size() <= max_n) return pts;
  Points out;
  out.reserve(max_n);
  const double step = static_cast<double>(pts.size()) / max_n;
  for (std::size_t k = 0; k < max_n; ++k) out.push_back(pts[static_cast<std::size_t>(k * step)]);
  return out;
}

}  // namespace

std::vector<PairGt> compute_pair_gt(const std::vector<Points>& fragments, const Poses& poses,
                                    const OverlapConfig& cfg) {
  cfg.validate();
  if (fragments.size() != poses.size()) throw InputError("compute_pair_gt: fragments and poses differ in number");
  const int n = static_cast<int>(fragments.size());
  std::vector<Points> world(n), samples(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Isometry3f T = poses[i].cast<float>();
    world[i].reserve(fragments[i].size());
    for (const auto& p : fragments[i]) world[i].push_back(T * p);
    samples[i] = strided(world[i], static_cast<std::size_t>(cfg.max_samples));
  }
  std::vector<std::unique_ptr<NeighbourGrid>> grids(n);
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < n; ++i) grids[i] = std::make_unique<NeighbourGrid>(world[i], cfg.radius);

  std::vector<std::pair<int, int>> candidates;
  const float r = static_cast<float>(cfg.radius);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      if (world[i].empty() || world[j].empty()) continue;
      const auto& a = grids[i]->box();
      const auto& b = grids[j]->box();
      if ((a.lo.array() > b.hi.array() + r).any() || (b.lo.array() > a.hi.array() + r).any()) continue;
      candidates.emplace_back(i, j);
    }
  std::vector<PairGt> out(candidates.size());
  std::vector<char> keep(candidates.size(), 0);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const int i = candidates[c].first, j = candidates[c].second;
    std::size_t hit_ij = 0;
    for (const auto& p : samples[i]) hit_ij += grids[j]->has_neighbour(p);
    const double f_ij = static_cast<double>(hit_ij) / samples[i].size();
    if (f_ij < cfg.min_overlap) continue;
    Points corr;  // j points (world) with a neighbour in i
    for (const auto& p : samples[j])
      if (grids[i]->has_neighbour(p)) corr.push_back(p);
    const double f_ji = static_cast<double>(corr.size()) / samples[j].size();
    PairGt& g = out[c];
    g.i = i;
    g.j = j;
    g.overlap_ij = f_ij;
    g.overlap_ji = f_ji;
    g.overlap = std::min(f_ij, f_ji);
    if (g.overlap < cfg.min_overlap) continue;
    g.T_i_j = (poses[i].inverse() * poses[j]).matrix();
    const Eigen::Isometry3f T_i_world = poses[i].inverse().cast<float>();
    Points in_i = strided(corr, static_cast<std::size_t>(cfg.info_max_correspondences));
    for (auto& p : in_i) p = T_i_world * p;
    g.info = information_matrix(in_i);
    g.correspondences = static_cast<int>(in_i.size());
    keep[c] = 1;
  }
  std::vector<PairGt> result;
  for (std::size_t c = 0; c < candidates.size(); ++c)
    if (keep[c]) result.push_back(out[c]);
  return result;  // candidates were generated in (i, j) order
}

}  // namespace spherenet::synth
