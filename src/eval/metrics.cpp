// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/eval/metrics.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace spherenet::eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

double ratio(int num, int den) { return den > 0 ? double(num) / den : kNaN; }
}  // namespace

std::vector<float> correspondence_residuals(const Points& source_keypoints, const Points& target_keypoints,
                                            const Correspondences& correspondences, const Eigen::Matrix4d& T_gt) {
  std::vector<float> out;
  out.reserve(correspondences.size());
  const Eigen::Matrix3d R = T_gt.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T_gt.topRightCorner<3, 1>();
  for (const auto& c : correspondences) {
    if (c.source < 0 || c.target < 0 || c.source >= int(source_keypoints.size()) ||
        c.target >= int(target_keypoints.size()))
      throw InputError("correspondence index out of range");
    const Eigen::Vector3d s = source_keypoints[c.source].cast<double>();
    const Eigen::Vector3d d = target_keypoints[c.target].cast<double>();
    out.push_back(float((R * s + t - d).norm()));
  }
  return out;
}

double inlier_ratio(const std::vector<float>& residuals, double tau1) {
  if (residuals.empty()) return 0.0;
  const auto n = std::count_if(residuals.begin(), residuals.end(), [&](float r) { return r <= tau1; });
  return double(n) / double(residuals.size());
}

Vector6d official_error_vector(const Eigen::Matrix4d& T_gt, const Eigen::Matrix4d& T_est) {
  const Eigen::Matrix4d E = T_gt.inverse() * T_est;
  Eigen::Quaterniond q(Eigen::Matrix3d(E.topLeftCorner<3, 3>()));
  q.normalize();
  // q and -q are the same rotation; the metric uses the representative with w >= 0.
  if (q.w() < 0) q.coeffs() *= -1.0;
  Vector6d xi;
  xi << E.topRightCorner<3, 1>(), q.x(), q.y(), q.z();
  return xi;
}

double official_rr_error(const Eigen::Matrix4d& T_gt, const Eigen::Matrix4d& T_est, const Matrix6d& info) {
  if (!(info(0, 0) > 0)) throw InputError("gt.info block with Info(0,0) <= 0");
  const Vector6d xi = official_error_vector(T_gt, T_est);
  return xi.dot(info * xi) / info(0, 0);
}

bool kitti_success(double rte, double rre_deg, const MetricThresholds& th) {
  return rte >= 0 && rre_deg >= 0 && rte < th.kitti_rte && rre_deg < th.kitti_rre_deg;
}

void score_pair(PairMetrics& pm, const Points& source_keypoints, const Points& target_keypoints,
                const Correspondences& correspondences, bool converged, const Eigen::Matrix4d& T_est,
                const Eigen::Matrix4d& T_gt, const Matrix6d* info, const MetricThresholds& th) {
  pm.evaluated = true;
  pm.residuals = correspondence_residuals(source_keypoints, target_keypoints, correspondences, T_gt);
  pm.num_correspondences = int(pm.residuals.size());
  pm.num_gt_inliers =
      int(std::count_if(pm.residuals.begin(), pm.residuals.end(), [&](float r) { return r <= th.inlier_distance; }));
  pm.inlier_ratio = inlier_ratio(pm.residuals, th.inlier_distance);
  pm.feature_match = pm.inlier_ratio > th.inlier_ratio;
  pm.converged = converged;
  pm.has_info = info != nullptr;
  pm.registered = false;
  pm.rr_error = -1.0;
  pm.rre_deg = pm.rte = -1.0;
  pm.kitti_ok = false;
  pm.T_est = Eigen::Matrix4d::Identity();
  if (!converged) return;  // an unconverged RANSAC has no estimate: a failure for every recall
  pm.T_est = T_est;
  pm.rre_deg = rotation_error_deg(T_gt.topLeftCorner<3, 3>(), T_est.topLeftCorner<3, 3>());
  pm.rte = translation_error(T_gt.topRightCorner<3, 1>(), T_est.topRightCorner<3, 1>());
  pm.kitti_ok = kitti_success(pm.rte, pm.rre_deg, th);
  if (info) {
    pm.rr_error = official_rr_error(T_gt, T_est, *info);
    pm.registered = pm.rr_error <= th.rr_rmse * th.rr_rmse;
  }
}

Summary summarize(const std::vector<const PairMetrics*>& pairs, const MetricThresholds& th) {
  Summary s;
  int fm = 0, rr_off = 0, rr_all = 0, n_info = 0, kitti = 0, n_reg = 0;
  double ir_sum = 0, rre_sum = 0, rte_sum = 0, t_sum = 0;
  for (const PairMetrics* p : pairs) {
    ++s.num_pairs;
    const bool counted_rr = p->has_info && !p->consecutive;
    if (counted_rr) ++s.num_rr_pairs;
    if (p->has_info) ++n_info;
    if (!p->evaluated) continue;
    ++s.num_evaluated;
    ir_sum += p->inlier_ratio;
    t_sum += p->seconds_align;
    fm += p->feature_match;
    kitti += p->kitti_ok;
    if (p->registered) {
      ++rr_all;
      rr_off += counted_rr;
    }
    // RRE/RTE are averaged over the successful pairs: official criterion where gt.info exists, the
    // KITTI criterion (RTE < 2 m, RRE < 5 deg) elsewhere (KITTI, ETH).
    if (p->has_info ? p->registered : p->kitti_ok) {
      ++n_reg;
      rre_sum += p->rre_deg;
      rte_sum += p->rte;
    }
  }
  s.fmr = ratio(fm, s.num_pairs);
  s.inlier_ratio = s.num_evaluated ? ir_sum / s.num_evaluated : kNaN;
  s.rr_official = ratio(rr_off, s.num_rr_pairs);
  s.rr_all = ratio(rr_all, n_info);
  s.rre_deg = n_reg ? rre_sum / n_reg : kNaN;
  s.rte = n_reg ? rte_sum / n_reg : kNaN;
  s.kitti_success = ratio(kitti, s.num_pairs);
  s.seconds_align = s.num_evaluated ? t_sum / s.num_evaluated : kNaN;
  return s;
}

namespace {
// Mean over the finite values only (a scene without gt.info has no RR; it does not drag the mean).
double finite_mean(const std::vector<double>& v) {
  double sum = 0;
  int n = 0;
  for (double x : v)
    if (std::isfinite(x)) sum += x, ++n;
  return n ? sum / n : kNaN;
}
}  // namespace

SceneSummaries summarize_by_scene(const std::vector<PairMetrics>& pairs, const MetricThresholds& th) {
  SceneSummaries out;
  std::vector<std::vector<const PairMetrics*>> groups;
  std::vector<const PairMetrics*> all;
  for (const auto& p : pairs) {
    auto it = std::find(out.scenes.begin(), out.scenes.end(), p.scene);
    if (it == out.scenes.end()) {
      out.scenes.push_back(p.scene);
      groups.emplace_back();
      it = out.scenes.end() - 1;
    }
    groups[it - out.scenes.begin()].push_back(&p);
    all.push_back(&p);
  }
  for (const auto& g : groups) out.per_scene.push_back(summarize(g, th));
  out.pooled = summarize(all, th);
  auto mean_of = [&](double Summary::*field) {
    std::vector<double> v;
    for (const auto& s : out.per_scene) v.push_back(s.*field);
    return finite_mean(v);
  };
  Summary& m = out.scene_mean;
  m.num_pairs = out.pooled.num_pairs;
  m.num_evaluated = out.pooled.num_evaluated;
  m.num_rr_pairs = out.pooled.num_rr_pairs;
  m.fmr = mean_of(&Summary::fmr);
  m.inlier_ratio = mean_of(&Summary::inlier_ratio);
  m.rr_official = mean_of(&Summary::rr_official);
  m.rr_all = mean_of(&Summary::rr_all);
  m.rre_deg = mean_of(&Summary::rre_deg);
  m.rte = mean_of(&Summary::rte);
  m.kitti_success = mean_of(&Summary::kitti_success);
  m.seconds_align = mean_of(&Summary::seconds_align);
  return out;
}

double fmr_at(const std::vector<const PairMetrics*>& pairs, double tau1, double tau2) {
  if (pairs.empty()) return kNaN;
  int fm = 0;
  for (const PairMetrics* p : pairs)
    if (p->evaluated && inlier_ratio(p->residuals, tau1) > tau2) ++fm;
  return double(fm) / double(pairs.size());
}

}  // namespace spherenet::eval
