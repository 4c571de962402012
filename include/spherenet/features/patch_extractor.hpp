// SPDX-License-Identifier: BSD-3-Clause
#pragma once
#include <spherenet/types.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace spherenet {

struct PatchConfig {
  float radius = 0.30f;         ///< support radius R in metres (paper: 0.30 for 3DMatch, 2.0 for KITTI)
  int points_per_patch = 2048;  ///< fixed patch size, so raw vote sums keep one scale across densities
};

/// Fixed-size sample of one keypoint's neighbourhood plus the full neighbourhood it was drawn from.
struct Patch {
  std::vector<int> neighbours;           ///< every cloud index within `radius` of the keypoint (LRF support)
  std::vector<int> sampled;              ///< exactly `points_per_patch` indices (empty if there were no neighbours)
  std::vector<float> squared_distances;  ///< squared distance of each neighbour to the keypoint (FLANN's)
};

/// Radius search (FLANN kd-tree) over a full-resolution cloud. The sampling rule follows the reference:
/// n > P neighbours -> a random subset of P without replacement; n <= P -> every neighbour repeated
/// floor(P / n) times and the remaining P mod n drawn at random without replacement. The keypoint's own
/// nearest cloud point is always in the sample. Thread-safe: `extract` may run concurrently.
class PatchExtractor {
 public:
  PatchExtractor(const Points& cloud, PatchConfig config = {});
  ~PatchExtractor();
  PatchExtractor(const PatchExtractor&) = delete;
  PatchExtractor& operator=(const PatchExtractor&) = delete;

  /// `seed` fixes the random subset (callers derive it from a user seed and the keypoint index).
  void extract(const Point& keypoint, std::uint64_t seed, Patch& out) const;

  const Points& cloud() const { return cloud_; }
  const PatchConfig& config() const { return config_; }

 private:
  struct Index;
  const Points& cloud_;
  PatchConfig config_;
  std::unique_ptr<Index> index_;
};

/// The neighbour nearest to the query (ties: the smaller index; -1 when there is none): the point every patch
/// sample keeps, for both front ends.
int nearest_neighbour(const std::vector<int>& neighbours, const std::vector<float>& squared_distances);

/// The sampling rule alone (exposed for tests): picks `count` entries of `neighbours` as above;
/// `must_keep` (an element of neighbours, or -1) is guaranteed to be in the result.
void sample_patch_indices(const std::vector<int>& neighbours, int count, int must_keep, std::uint64_t seed,
                          std::vector<int>& out);

/// The same rule drawing from the project's Rng (SplitMix64) instead of std::mt19937_64: several
/// times cheaper per patch, but another random subset for the same seed (the fast front end's).
void sample_patch_indices_fast(const std::vector<int>& neighbours, int count, int must_keep, std::uint64_t seed,
                               std::vector<int>& out);

}  // namespace spherenet
