// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/registration/ransac.hpp>

#include <spherenet/util/timer.hpp>

#include "util/pcl_quiet.hpp"

#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_registration.h>

#include <Eigen/Geometry>

#include <numeric>

namespace spherenet {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

// PCL seeds its sample generator with a constant (or the clock); we want the user's seed. With a
// min_sample_distance the degenerate-sample test is ours (see RansacConfig), on both sides of the match.
class SeededRegistrationModel : public pcl::SampleConsensusModelRegistration<pcl::PointXYZ> {
 public:
  SeededRegistrationModel(const Cloud::ConstPtr& cloud, const pcl::Indices& indices, std::uint64_t seed,
                          const Points& src, const Points& dst, float min_sample_distance)
      : pcl::SampleConsensusModelRegistration<pcl::PointXYZ>(cloud, indices, false),
        src_(src),
        dst_(dst),
        min_d2_(min_sample_distance * min_sample_distance),
        own_rule_(min_sample_distance > 0.f) {
    rng_alg_.seed(static_cast<unsigned>(seed ^ (seed >> 32)));
  }

  // Every sample model RANSAC scores passes through here: offered to the pool / log when they are set.
  std::size_t countWithinDistance(const Eigen::VectorXf& coefficients, const double threshold) const override {
    const std::size_t count =
        pcl::SampleConsensusModelRegistration<pcl::PointXYZ>::countWithinDistance(coefficients, threshold);
    if ((pool_ != nullptr && static_cast<int>(count) > pool_->entry_count()) || log_ != nullptr) {
      const Eigen::Matrix4d T =
          Eigen::Map<const Eigen::Matrix<float, 4, 4, Eigen::RowMajor>>(coefficients.data()).cast<double>();
      if (pool_ != nullptr) pool_->add(T, static_cast<int>(count));
      if (log_ != nullptr) log_->push_back({T, static_cast<int>(count), -1.0});
    }
    return count;
  }
  void record(PosePool* pool, std::vector<PoseCandidate>* log) {
    pool_ = pool;
    log_ = log;
  }

  bool isSampleGood(const pcl::Indices& samples) const override {
    if (!own_rule_) return pcl::SampleConsensusModelRegistration<pcl::PointXYZ>::isSampleGood(samples);
    if (samples.size() != 3) return false;
    for (const Points* side : {&src_, &dst_}) {
      const Point& a = (*side)[static_cast<std::size_t>(samples[0])];
      const Point& b = (*side)[static_cast<std::size_t>(samples[1])];
      const Point& c = (*side)[static_cast<std::size_t>(samples[2])];
      if ((a - b).squaredNorm() <= min_d2_ || (a - c).squaredNorm() <= min_d2_ || (b - c).squaredNorm() <= min_d2_)
        return false;
    }
    return true;
  }

 private:
  const Points& src_;
  const Points& dst_;
  float min_d2_;
  bool own_rule_;
  PosePool* pool_ = nullptr;  // RANSAC is serial here (PCL's default), so no lock is needed
  std::vector<PoseCandidate>* log_ = nullptr;
};

// Exposes the number of iterations PCL actually ran (its adaptive stop usually ends well before the cap).
class CountingRansac : public pcl::RandomSampleConsensus<pcl::PointXYZ> {
 public:
  using pcl::RandomSampleConsensus<pcl::PointXYZ>::RandomSampleConsensus;
  int iterations_run() const { return iterations_; }
};

std::vector<int> inliers_of(const Eigen::Matrix4d& T, const Points& src, const Points& dst, float threshold) {
  const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
  const float t2 = threshold * threshold;
  std::vector<int> in;
  for (std::size_t i = 0; i < src.size(); ++i)
    if ((R * src[i] + t - dst[i]).squaredNorm() <= t2) in.push_back(static_cast<int>(i));
  return in;
}

Points select(const Points& pts, const std::vector<int>& idx) {
  Points out;
  out.reserve(idx.size());
  for (int i : idx) out.push_back(pts[static_cast<std::size_t>(i)]);
  return out;
}

}  // namespace

Eigen::Matrix4d fit_rigid(const Points& src, const Points& dst) {
  if (src.size() != dst.size() || src.size() < 3) throw std::invalid_argument("fit_rigid: need >= 3 pairs");
  Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    a.col(static_cast<Eigen::Index>(i)) = src[i].cast<double>();
    b.col(static_cast<Eigen::Index>(i)) = dst[i].cast<double>();
  }
  return Eigen::umeyama(a, b, false);
}

RansacResult estimate_rigid_ransac(const Points& source, const Points& target, const Correspondences& correspondences,
                                   const RansacConfig& config, std::uint64_t seed) {
  const PclQuiet quiet;  // our results report what PCL would print
  RansacResult result;
  if (correspondences.size() < 3) return result;
  // Matched pairs as two aligned clouds: row i of each is correspondence i.
  Points src, dst;
  src.reserve(correspondences.size());
  dst.reserve(correspondences.size());
  Cloud::Ptr src_cloud(new Cloud), dst_cloud(new Cloud);
  for (const auto& c : correspondences) {
    src.push_back(source.at(static_cast<std::size_t>(c.source)));
    dst.push_back(target.at(static_cast<std::size_t>(c.target)));
    pcl::PointXYZ ps, pd;
    ps.getVector3fMap() = src.back();
    pd.getVector3fMap() = dst.back();
    src_cloud->push_back(ps);
    dst_cloud->push_back(pd);
  }
  pcl::Indices indices(correspondences.size());
  std::iota(indices.begin(), indices.end(), 0);
  std::shared_ptr<SeededRegistrationModel> seeded(
      new SeededRegistrationModel(src_cloud, indices, seed, src, dst, config.min_sample_distance));
  PosePool pool(config.keep_hypotheses);
  seeded->record(config.keep_hypotheses > 0 ? &pool : nullptr, config.hypothesis_log);
  pcl::SampleConsensusModelRegistration<pcl::PointXYZ>::Ptr model = seeded;
  model->setInputTarget(dst_cloud, indices);
  CountingRansac sac(model, config.inlier_threshold);
  sac.setMaxIterations(config.max_iterations);
  sac.setProbability(config.confidence);
  const bool found = sac.computeModel();
  seeded->record(nullptr, nullptr);
  result.hypotheses = pool.sorted();
  if (!found) return result;  // PCL found no model: report failure, never its identity
  result.iterations = sac.iterations_run();
  Eigen::VectorXf coeffs;
  sac.getModelCoefficients(coeffs);
  Eigen::Matrix4d T = Eigen::Map<const Eigen::Matrix<float, 4, 4, Eigen::RowMajor>>(coeffs.data()).cast<double>();
  std::vector<int> inliers = inliers_of(T, src, dst, config.inlier_threshold);
  if (inliers.size() < 3) return result;
  // Least-squares refit on the inliers, repeated while it gains inliers (it usually settles in 1-3 rounds).
  for (int round = 0; config.refine && round < 10; ++round) {
    const Eigen::Matrix4d T_fit = fit_rigid(select(src, inliers), select(dst, inliers));
    std::vector<int> refit = inliers_of(T_fit, src, dst, config.inlier_threshold);
    if (refit.size() < inliers.size()) break;
    const bool grew = refit.size() > inliers.size();
    T = T_fit;
    inliers.swap(refit);
    if (!grew) break;
  }
  result.converged = true;
  result.T_target_source = T;
  result.inliers = std::move(inliers);
  return result;
}

Estimate RansacEstimator::estimate(const Points& source, const Points& target, const MatchSet& matches, float threshold,
                                   int keep_hypotheses) const {
  Stopwatch watch;
  RansacConfig config = config_;
  config.inlier_threshold = threshold;
  config.keep_hypotheses = keep_hypotheses;
  RansacResult sac = estimate_rigid_ransac(source, target, matches.mutual, config, seed_);
  Estimate e =
      make_estimate(name(), sac.converged, sac.T_target_source, std::move(sac.inliers), std::move(sac.hypotheses));
  e.stats.ransac_iterations = sac.iterations;
  e.stats.ransac_seconds = watch.seconds();
  return e;
}

}  // namespace spherenet
