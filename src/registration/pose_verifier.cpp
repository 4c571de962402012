// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/pose_verifier.hpp>

#include <spherenet/points/voxel_grid.hpp>

#include "util/pcl_quiet.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace spherenet {

void check_verify_config(const VerifyConfig& c) {
  if (c.top_k < 0 || !(c.distance_ratio > 0.f) || !std::isfinite(c.distance_ratio) || !(c.voxel_ratio >= 0.f) ||
      !std::isfinite(c.voxel_ratio) || c.max_source_points < 1 ||
      !(c.min_inlier_share >= 0.0 && c.min_inlier_share <= 1.0) || !(c.same_rotation_deg >= 0.0) ||
      !(c.same_translation >= 0.0) || c.refine_rounds < 0)
    throw InputError(
        "verification: invalid configuration (top_k >= 0, distance ratio > 0, voxel ratio >= 0, max source points >= "
        "1, min inlier share in [0, 1])");
}

namespace {

// The candidate with the largest score(k) among those with at least min_inlier_share x the most inliers (ties: more
// inliers, then the earlier); -1 for none. Shared by the surface-overlap and the free-space choice.
template <typename Score>
int best_above_inlier_floor(const std::vector<PoseCandidate>& candidates, double min_inlier_share, Score score) {
  int most = 0;
  for (const PoseCandidate& c : candidates) most = std::max(most, c.inliers);
  const double floor = min_inlier_share * most;
  int best = -1;
  double best_score = 0.0;
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    const PoseCandidate& c = candidates[k];
    if (static_cast<double>(c.inliers) < floor) continue;
    const double sc = score(k);
    if (best < 0 || sc > best_score ||
        (sc == best_score && c.inliers > candidates[static_cast<std::size_t>(best)].inliers)) {
      best = static_cast<int>(k);
      best_score = sc;
    }
  }
  return best;
}

// Translations closer than sqrt(t2) and a relative rotation angle below the limit: cos(angle / 2) =
// (1 + tr(Ra^T Rb))^(1/2) / 2 above cos(limit / 2).
bool within(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, double cos_half_angle, double t2) {
  if ((a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).squaredNorm() >= t2) return false;
  const double tr = (a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>()).trace();
  return std::sqrt(std::max(0.0, 1.0 + tr)) / 2.0 > cos_half_angle;
}

}  // namespace

// ------------------------------------------------------------------ PosePool

PosePool::PosePool(int capacity, double same_rotation_deg, double same_translation)
    : capacity_(std::max(capacity, 0)),
      cos_half_angle_(std::cos(same_rotation_deg * M_PI / 360.0)),
      same_t2_(same_translation * same_translation) {}

bool PosePool::same(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) const {
  return within(a, b, cos_half_angle_, same_t2_);
}

bool same_pose(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, double same_rotation_deg, double same_translation) {
  return within(a, b, std::cos(same_rotation_deg * M_PI / 360.0), same_translation * same_translation);
}

int PosePool::entry_count() const {
  if (static_cast<int>(entries_.size()) < capacity_) return 0;
  int m = entries_.front().pose.inliers;
  for (const Entry& e : entries_) m = std::min(m, e.pose.inliers);
  return m;
}

void PosePool::add(const Eigen::Matrix4d& T, int inliers) {
  if (capacity_ == 0 || !T.allFinite()) return;
  const bool full = static_cast<int>(entries_.size()) >= capacity_;
  if (full && inliers <= entry_count()) return;  // cannot enter, and cannot improve a kept cluster either
  for (Entry& e : entries_)
    if (same(e.pose.T, T)) {
      if (inliers > e.pose.inliers) e.pose = {T, inliers, -1.0};  // keeps the cluster's order
      return;
    }
  entries_.push_back({{T, inliers, -1.0}, next_order_++});
  if (static_cast<int>(entries_.size()) > capacity_) {
    // Evict the weakest (ties: the latest offered).
    auto worst = entries_.begin();
    for (auto it = entries_.begin(); it != entries_.end(); ++it)
      if (it->pose.inliers < worst->pose.inliers ||
          (it->pose.inliers == worst->pose.inliers && it->order > worst->order))
        worst = it;
    entries_.erase(worst);
  }
}

std::vector<PoseCandidate> PosePool::sorted() const {
  std::vector<Entry> e = entries_;
  std::sort(e.begin(), e.end(), [](const Entry& a, const Entry& b) {
    return a.pose.inliers != b.pose.inliers ? a.pose.inliers > b.pose.inliers : a.order < b.order;
  });
  std::vector<PoseCandidate> out;
  out.reserve(e.size());
  for (const Entry& x : e) out.push_back(x.pose);
  return out;
}

// ------------------------------------------------------------------ SurfaceOverlap

struct SurfaceOverlap::Grid {
  Eigen::Vector3f origin = Eigen::Vector3f::Zero();
  float inv_h = 1.f;
  int nx = 0, ny = 0, nz = 0;
  std::vector<std::uint8_t> marked;
  bool on(const Eigen::Vector3f& p) const {
    const Eigen::Vector3f q = (p - origin) * inv_h;
    if (!(q.x() >= 0.f && q.y() >= 0.f && q.z() >= 0.f)) return false;  // also rejects NaN
    const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y()), z = static_cast<int>(q.z());
    if (x >= nx || y >= ny || z >= nz) return false;
    return marked[(static_cast<std::size_t>(z) * ny + y) * nx + x] != 0;
  }
};

SurfaceOverlap::SurfaceOverlap(const Points& source_surface, const Points& target_surface, float tau,
                               int max_source_points)
    : grid_(std::make_unique<Grid>()) {
  if (!(tau > 0.f) || !std::isfinite(tau)) throw InputError("surface overlap: tau must be positive");
  const std::size_t n = source_surface.size();
  const std::size_t keep = std::min<std::size_t>(n, static_cast<std::size_t>(std::max(max_source_points, 1)));
  samples_.reserve(keep);
  // Evenly strided subset (the surface is in voxel order, so a stride spreads over the whole cloud).
  for (std::size_t k = 0; k < keep; ++k) samples_.push_back(source_surface[k * n / keep]);
  if (target_surface.empty()) return;
  Grid& g = *grid_;
  Eigen::Vector3f lo = target_surface.front(), hi = lo;
  for (const Point& p : target_surface) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  // Cell h = tau / 2, coarsened while the grid would exceed 64 M cells (a very large cloud).
  float h = tau / 2.f;
  for (;;) {
    const Eigen::Vector3f ext = (hi - lo).array() + 2.f * tau;
    const double cells = std::ceil(ext.x() / h + 1) * std::ceil(ext.y() / h + 1) * std::ceil(ext.z() / h + 1);
    if (cells <= 64e6) break;
    h *= 2.f;
  }
  g.origin = lo.array() - tau;
  g.inv_h = 1.f / h;
  const Eigen::Vector3f ext = (hi - lo).array() + 2.f * tau;
  g.nx = static_cast<int>(std::ceil(ext.x() / h)) + 1;
  g.ny = static_cast<int>(std::ceil(ext.y() / h)) + 1;
  g.nz = static_cast<int>(std::ceil(ext.z() / h)) + 1;
  std::vector<std::uint8_t> occupied(static_cast<std::size_t>(g.nx) * g.ny * g.nz, 0);
  for (const Point& p : target_surface) {
    const Eigen::Vector3f q = (p - g.origin) * g.inv_h;
    const int x = std::min(static_cast<int>(q.x()), g.nx - 1), y = std::min(static_cast<int>(q.y()), g.ny - 1),
              z = std::min(static_cast<int>(q.z()), g.nz - 1);
    occupied[(static_cast<std::size_t>(z) * g.ny + y) * g.nx + x] = 1;
  }
  // Dilation by the cell offsets whose centre distance is within tau.
  const int r = static_cast<int>(std::floor(tau / h + 1e-4f));
  std::vector<Eigen::Vector3i> stencil;
  for (int dz = -r; dz <= r; ++dz)
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx)
        if ((dx * dx + dy * dy + dz * dz) * h * h <= tau * tau * (1.f + 1e-4f)) stencil.emplace_back(dx, dy, dz);
  g.marked.assign(occupied.size(), 0);
  for (int z = 0; z < g.nz; ++z)
    for (int y = 0; y < g.ny; ++y)
      for (int x = 0; x < g.nx; ++x) {
        if (!occupied[(static_cast<std::size_t>(z) * g.ny + y) * g.nx + x]) continue;
        for (const Eigen::Vector3i& d : stencil) {
          const int a = x + d.x(), b = y + d.y(), c = z + d.z();
          if (a < 0 || b < 0 || c < 0 || a >= g.nx || b >= g.ny || c >= g.nz) continue;
          g.marked[(static_cast<std::size_t>(c) * g.ny + b) * g.nx + a] = 1;
        }
      }
}

SurfaceOverlap::~SurfaceOverlap() = default;

int SurfaceOverlap::num_samples() const { return static_cast<int>(samples_.size()); }

double SurfaceOverlap::fraction(const Eigen::Matrix4d& T) const {
  if (samples_.empty() || grid_->marked.empty()) return 0.0;
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  std::size_t on = 0;
  for (const Point& p : samples_) on += grid_->on(R * p + t) ? 1u : 0u;
  return static_cast<double>(on) / static_cast<double>(samples_.size());
}

// ------------------------------------------------------------------ FreeSpace

void check_free_space_config(const FreeSpaceConfig& c) {
  if (c.top_k < 0 || !(c.margin_ratio > 0.f) || !std::isfinite(c.margin_ratio) || !(c.bin_deg >= 0.01f) ||
      !(c.bin_deg <= 90.f) || c.min_keypoints < 0 || !(c.power >= 0.0) || !std::isfinite(c.power) ||
      !(c.min_inlier_share >= 0.0 && c.min_inlier_share <= 1.0))
    throw InputError(
        "free-space re-ranking: invalid configuration (top_k >= 0, margin ratio > 0, bin in [0.01, 90] deg, "
        "min keypoints >= 0, power >= 0, min inlier share in [0, 1])");
}

FreeSpace::FreeSpace(const Points& cloud, const Eigen::Vector3f& viewpoint, float bin_deg, float margin)
    : viewpoint_(viewpoint), bin_rad_(bin_deg * static_cast<float>(M_PI / 180.0)), margin_(margin) {
  nu_ = static_cast<int>(std::ceil(2.0 * M_PI / bin_rad_));
  nv_ = static_cast<int>(std::ceil(M_PI / bin_rad_)) + 1;
  nearest_.assign(static_cast<std::size_t>(nu_) * nv_, std::numeric_limits<float>::infinity());
  for (const Point& p : cloud) {
    float r = 0.f;
    const int b = bin_of(p, r);
    if (b >= 0) nearest_[static_cast<std::size_t>(b)] = std::min(nearest_[static_cast<std::size_t>(b)], r);
  }
}

int FreeSpace::bin_of(const Eigen::Vector3f& p, float& range) const {
  const Eigen::Vector3f d = p - viewpoint_;
  range = d.norm();
  if (!(range > 1e-6f) || !std::isfinite(range)) return -1;
  const float az = std::atan2(d.y(), d.x()) + static_cast<float>(M_PI);
  const float el = std::asin(std::clamp(d.z() / range, -1.f, 1.f)) + static_cast<float>(M_PI / 2);
  const int u = std::min(nu_ - 1, std::max(0, static_cast<int>(az / bin_rad_)));
  const int v = std::min(nv_ - 1, std::max(0, static_cast<int>(el / bin_rad_)));
  return v * nu_ + u;
}

FreeSpace::Count FreeSpace::count(const Points& points, const Eigen::Matrix4d& T) const {
  Count c;
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  for (const Point& p : points) {
    float r = 0.f;
    const int b = bin_of(R * p + t, r);
    if (b < 0) continue;
    const float near = nearest_[static_cast<std::size_t>(b)];
    if (!std::isfinite(near)) continue;
    ++c.known;
    if (r < near - margin_) ++c.violating;
  }
  return c;
}

bool plausible_viewpoint(const Points& cloud, const Eigen::Vector3f& viewpoint) {
  if (cloud.empty()) return false;
  Eigen::Vector3f lo = cloud.front(), hi = cloud.front();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Point& p : cloud) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    sum += p.cast<double>();
  }
  const Eigen::Vector3f centroid = (sum / static_cast<double>(cloud.size())).cast<float>();
  return (viewpoint - centroid).norm() <= 2.f * (hi - lo).norm();
}

double free_space_share(const FreeSpace& source_space, const FreeSpace& target_space, const Points& source,
                        const Points& target, const Eigen::Matrix4d& T_target_source) {
  const FreeSpace::Count a = target_space.count(source, T_target_source);
  const FreeSpace::Count b = source_space.count(target, T_target_source.inverse());
  const long known = a.known + b.known;
  return known > 0 ? static_cast<double>(a.violating + b.violating) / static_cast<double>(known) : 0.0;
}

int choose_by_free_space(const std::vector<PoseCandidate>& candidates, const std::vector<int>& support,
                         double min_inlier_share, double power) {
  if (support.size() != candidates.size())
    throw std::invalid_argument("choose_by_free_space: one support count per candidate");
  return best_above_inlier_floor(candidates, min_inlier_share, [&](std::size_t k) {
    return support[k] * std::pow(1.0 - std::clamp(candidates[k].free_space, 0.0, 1.0), power);
  });
}

// ------------------------------------------------------------------ helpers

Points verification_surface(const Points& cloud, const VerifyConfig& config, float inlier_threshold) {
  const float voxel = config.voxel_ratio * inlier_threshold;
  Points surface = voxel > 0.f ? voxel_downsample(cloud, voxel) : cloud;
  if (!(config.min_variation > 0.f) || surface.size() < 3) return surface;
  const PclQuiet quiet;
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  pc->reserve(surface.size());
  for (const Point& p : surface) {
    pcl::PointXYZ q;
    q.getVector3fMap() = p;
    pc->push_back(q);
  }
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(pc);
  ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  ne.setRadiusSearch(config.variation_radius_ratio * inlier_threshold);
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  Points kept;
  for (std::size_t i = 0; i < surface.size(); ++i)
    if (normals[i].curvature >= config.min_variation) kept.push_back(surface[i]);  // NaN (too few neighbours): out
  return kept;
}

std::vector<int> correspondence_inliers(const Points& source, const Points& target,
                                        const Correspondences& correspondences, const Eigen::Matrix4d& T,
                                        float threshold) {
  const float t2 = threshold * threshold;
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  std::vector<int> in;
  for (std::size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if ((R * source[static_cast<std::size_t>(c.source)] + t - target[static_cast<std::size_t>(c.target)])
            .squaredNorm() < t2)
      in.push_back(static_cast<int>(i));
  }
  return in;
}

std::vector<int> refine_on_inliers(const Points& source, const Points& target, const Correspondences& correspondences,
                                   float threshold, int rounds, Eigen::Matrix4d& T) {
  const auto inliers_of = [&](const Eigen::Matrix4d& M) {
    return correspondence_inliers(source, target, correspondences, M, threshold);
  };
  std::vector<int> inliers = inliers_of(T);
  for (int round = 0; round < rounds && inliers.size() >= 3; ++round) {
    Eigen::Matrix3Xd a(3, inliers.size()), b(3, inliers.size());
    for (std::size_t k = 0; k < inliers.size(); ++k) {
      const Correspondence& c = correspondences[static_cast<std::size_t>(inliers[k])];
      a.col(static_cast<Eigen::Index>(k)) = source[static_cast<std::size_t>(c.source)].cast<double>();
      b.col(static_cast<Eigen::Index>(k)) = target[static_cast<std::size_t>(c.target)].cast<double>();
    }
    const Eigen::Matrix4d fit = Eigen::umeyama(a, b, false);
    if (!fit.allFinite()) break;
    std::vector<int> refit = inliers_of(fit);
    if (refit.size() < inliers.size()) break;
    const bool grew = refit.size() > inliers.size();
    T = fit;
    inliers.swap(refit);
    if (!grew) break;
  }
  return inliers;
}

int choose_by_overlap(std::vector<PoseCandidate>& candidates, const SurfaceOverlap& overlap, double min_inlier_share,
                      bool overlap_only, bool inliers_only, const std::vector<int>* support) {
  if (candidates.empty()) return -1;
  if (support != nullptr && support->size() != candidates.size())
    throw std::invalid_argument("choose_by_overlap: one support count per candidate");
  for (PoseCandidate& c : candidates) c.overlap = overlap.fraction(c.T);
  const auto count = [&](std::size_t k) {
    return static_cast<double>(support != nullptr ? (*support)[k] : candidates[k].inliers);
  };
  return best_above_inlier_floor(candidates, min_inlier_share, [&](std::size_t k) {
    const PoseCandidate& c = candidates[k];
    return overlap_only ? c.overlap : inliers_only ? count(k) : c.overlap * count(k);
  });
}

}  // namespace spherenet
