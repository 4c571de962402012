// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The describe stage: a cloud in, keypoints and one descriptor per keypoint out. SCNN and FPFH implement
// one interface; the registrar draws the keypoints the same way for both (on the describer's sampling copy
// of the cloud, seeded) and lets the describer compute the descriptors.
#include <spherenet/features/fpfh.hpp>
#include <spherenet/features/spheroid_generator.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <memory>
#include <string>

namespace spherenet {

class ScnnModel;

/// Seconds spent describing one cloud, by stage (a stage the descriptor does not run stays 0).
struct FeatureTimes {
  double downsample = 0.0;  ///< voxel grid for keypoint sampling / the FPFH surface / the verification surface
  double keypoints = 0.0;
  double fpfh = 0.0;       ///< FPFH: normals + histograms
  double spheroids = 0.0;  ///< SCNN: patches + LRF + spherical voxels
  double network = 0.0;    ///< SCNN: TorchScript forward
  double total() const { return downsample + keypoints + fpfh + spheroids + network; }
};

/// Keypoints and their descriptors for one cloud; reusable across many registrations.
struct Features {
  Points keypoints;
  DescriptorMatrix descriptors;  ///< one L2-normalised row per keypoint
  /// the cloud's sensor in its frame, for the free-space check: the origin (0 0 0) unless the cloud was
  /// recentred (Registrar::align with offsets sets -offset)
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();
  Points surface;  ///< the cloud downsampled for the surface-overlap verification; empty where it does not run
  /// the cloud voxelised at the trust distance, which the verdict lays the other cloud onto
  /// (surface_evidence.hpp); empty: the verdict goes without
  Points evidence_surface;
  FeatureTimes times;
};

/// The copy of a cloud keypoints are drawn from (points; empty: the cloud itself), and from the same sort of
/// the cloud every occupied voxel of its grid (what voxel_downsample(cloud, voxel_size) returns), so that a
/// caller who needs that grid too (the evidence surface) need not voxelise the cloud again.
struct SamplingCopy {
  Points points;
  Points every_voxel;
  float voxel_size = 0.f;  ///< 0: no grid (points and every_voxel empty)
};

/// What a describer keeps of one cloud between calls of compute() for it (SCNN: the patch search index),
/// from Describer::prepare(cloud); the cloud must outlive it.
class PreparedCloud {
 public:
  virtual ~PreparedCloud() = default;
};

class Describer {
 public:
  virtual ~Describer() = default;
  virtual std::string name() const = 0;  ///< "scnn", "fpfh"
  virtual SamplingCopy sampling_copy(const Points& cloud) const = 0;
  /// The surface describe_at() hands to compute() for keypoints given from outside; empty: the cloud.
  virtual Points surface_for_given_keypoints(const Points& cloud) const = 0;
  /// State that compute() reuses for `cloud` over several calls (the registrar's keypoint rounds), so that
  /// a round does not rebuild it; null where the describer keeps none (the default).
  virtual std::unique_ptr<PreparedCloud> prepare(const Points& cloud) const;
  /// Appends to f.descriptors (and adds to its times) the rows of f.keypoints[first..), keeping the rows
  /// before: each keypoint gets the descriptor it would get in one call over all of them. `surface` is what
  /// sampling_copy() or surface_for_given_keypoints() returned, or the cloud where they returned nothing.
  /// `prepared`: this describer's prepare(cloud), or null. Either way the descriptors are the same.
  virtual void compute(const Points& cloud, const Points& surface, std::uint64_t seed, Features& f, std::size_t first,
                       const PreparedCloud* prepared) const = 0;
};

/// FPFH (PCL) on a voxel surface of the cloud; keypoints are drawn from that surface.
class FpfhDescriber final : public Describer {
 public:
  FpfhDescriber(FpfhConfig config, int num_threads);
  std::string name() const override { return "fpfh"; }
  SamplingCopy sampling_copy(const Points& cloud) const override;
  Points surface_for_given_keypoints(const Points& cloud) const override;
  void compute(const Points& cloud, const Points& surface, std::uint64_t seed, Features& f, std::size_t first,
               const PreparedCloud* prepared) const override;

 private:
  FpfhConfig config_;
  int threads_;
};

/// Where SCNN draws its keypoints: a voxel copy (voxel_size, R / 6 by default; 0: the full cloud) without
/// the voxels of stray points (min_points; 0: from the cloud's density, 1: every voxel), so keypoints
/// spread over the surface instead of crowding where the sensor was close.
struct KeypointSampling {
  float voxel_size = 0.05f;
  int min_points = 0;
};

/// The SphereNet descriptor: a radius patch per keypoint from the full cloud, its LRF and spherical voxel
/// grid (spheroid_generator), and the TorchScript network.
class ScnnDescriber final : public Describer {
 public:
  ScnnDescriber(std::shared_ptr<const ScnnModel> model, SpheroidConfig spheroid, KeypointSampling sampling,
                int num_threads);
  std::string name() const override { return "scnn"; }
  SamplingCopy sampling_copy(const Points& cloud) const override;
  Points surface_for_given_keypoints(const Points& cloud) const override { return {}; }
  /// The spheroid generator over `cloud` (its cell index or kd-tree).
  std::unique_ptr<PreparedCloud> prepare(const Points& cloud) const override;
  void compute(const Points& cloud, const Points& surface, std::uint64_t seed, Features& f, std::size_t first,
               const PreparedCloud* prepared) const override;

 private:
  std::shared_ptr<const ScnnModel> model_;
  SpheroidConfig spheroid_;
  KeypointSampling sampling_;
  int threads_;
};

}  // namespace spherenet
