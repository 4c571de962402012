// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/patch_extractor.hpp>

#include "features/patch_kernels.hpp"

#include <flann/flann.hpp>

#include <algorithm>
#include <random>

#include <spherenet/util/random.hpp>

namespace spherenet {

struct PatchExtractor::Index {
  flann::KDTreeSingleIndex<flann::L2_Simple<float>> tree;
  explicit Index(const Points& cloud)
      : tree(flann::Matrix<float>(const_cast<float*>(cloud.front().data()), cloud.size(), 3),
             flann::KDTreeSingleIndexParams(15)) {
    tree.buildIndex();
  }
};

PatchExtractor::PatchExtractor(const Points& cloud, PatchConfig config) : cloud_(cloud), config_(config) {
  if (cloud.empty()) throw InputError("PatchExtractor: empty cloud");
  if (config.radius <= 0.f || config.points_per_patch <= 0)
    throw InputError("PatchExtractor: radius and points_per_patch must be positive");
  index_ = std::make_unique<Index>(cloud);
}

PatchExtractor::~PatchExtractor() = default;

namespace {

// The sampling rule of sample_patch_indices; draw(bound) returns a uniform integer in [0, bound).
template <class Draw>
void sample_with(const std::vector<int>& neighbours, int count, int must_keep, Draw&& draw, std::vector<int>& out) {
  out.clear();
  const std::size_t n = neighbours.size();
  if (n == 0 || count <= 0) return;
  const std::size_t want = static_cast<std::size_t>(count);
  if (n > want) {
    // Random subset without replacement; the keypoint's own point is placed first so it is always kept.
    out.assign(neighbours.begin(), neighbours.end());
    std::size_t start = 0;
    if (must_keep >= 0) {
      const auto it = std::find(out.begin(), out.end(), must_keep);
      if (it != out.end()) {
        std::iter_swap(out.begin(), it);
        start = 1;
      }
    }
    for (std::size_t i = start; i < want; ++i) std::swap(out[i], out[i + draw(n - i)]);
    out.resize(want);
    return;
  }
  // Too few neighbours: every one repeated floor(P/n) times, the remainder drawn without replacement.
  const std::size_t copies = want / n;
  const std::size_t rest = want % n;
  out.reserve(want);
  for (std::size_t c = 0; c < copies; ++c) out.insert(out.end(), neighbours.begin(), neighbours.end());
  std::vector<int> pool(neighbours.begin(), neighbours.end());
  for (std::size_t i = 0; i < rest; ++i) {
    std::swap(pool[i], pool[i + draw(n - i)]);
    out.push_back(pool[i]);
  }
}

}  // namespace

void sample_patch_indices(const std::vector<int>& neighbours, int count, int must_keep, std::uint64_t seed,
                          std::vector<int>& out) {
  std::mt19937_64 rng(seed);
  sample_with(
      neighbours, count, must_keep, [&](std::size_t bound) { return static_cast<std::size_t>(rng() % bound); }, out);
}

void sample_patch_indices_fast(const std::vector<int>& neighbours, int count, int must_keep, std::uint64_t seed,
                               std::vector<int>& out) {
  // SplitMix64 and a multiply-shift range reduction (Lemire): no 64-bit division per draw, and the
  // generator's state is one word (mt19937_64 seeds 312 of them for every patch).
  Rng rng(seed);
  sample_with(
      neighbours, count, must_keep,
      [&](std::size_t bound) {
        return static_cast<std::size_t>((static_cast<unsigned __int128>(rng.next()) * bound) >> 64);
      },
      out);
}

namespace {

// FLANN's radius search appends to a result set in tree order; this one appends straight into the
// caller's reused buffers (FLANN's own copies into a fresh vector of vectors on every call). Same
// acceptance test as flann::RadiusResultSet (dist < radius^2), same order.
class NeighbourSink : public flann::ResultSet<float> {
 public:
  NeighbourSink(float radius2, std::vector<int>& indices, std::vector<float>& distances2)
      : radius2_(radius2), indices_(indices), distances2_(distances2) {
    indices_.clear();
    distances2_.clear();
  }
  bool full() const override { return true; }
  float worstDist() const override { return radius2_; }
  void addPoint(float dist, std::size_t index) override {
    if (dist < radius2_) {
      indices_.push_back(static_cast<int>(index));
      distances2_.push_back(dist);
    }
  }

 private:
  float radius2_;
  std::vector<int>& indices_;
  std::vector<float>& distances2_;
};

}  // namespace

int nearest_neighbour(const std::vector<int>& neighbours, const std::vector<float>& squared_distances) {
  return patch_kernels::best().nearest(neighbours.data(), squared_distances.data(), neighbours.size());
}

void PatchExtractor::extract(const Point& keypoint, std::uint64_t seed, Patch& out) const {
  NeighbourSink sink(config_.radius * config_.radius, out.neighbours, out.squared_distances);
  index_->tree.findNeighbors(sink, keypoint.data(), flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED, 0.f, false));
  // FLANN's result order is fixed by the (deterministically built) tree and the query, so the sample
  // is reproducible without sorting the neighbours (a sort cost more than the search itself).
  sample_patch_indices(out.neighbours, config_.points_per_patch,
                       nearest_neighbour(out.neighbours, out.squared_distances), seed, out.sampled);
}

}  // namespace spherenet
