// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/patch_extractor.hpp>

#include <flann/flann.hpp>

#include <algorithm>
#include <random>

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

void sample_patch_indices(const std::vector<int>& neighbours, int count, int must_keep, std::uint64_t seed,
                          std::vector<int>& out) {
  out.clear();
  const std::size_t n = neighbours.size();
  if (n == 0 || count <= 0) return;
  std::mt19937_64 rng(seed);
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
    for (std::size_t i = start; i < want; ++i) std::swap(out[i], out[i + rng() % (n - i)]);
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
    std::swap(pool[i], pool[i + rng() % (n - i)]);
    out.push_back(pool[i]);
  }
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

void PatchExtractor::extract(const Point& keypoint, std::uint64_t seed, Patch& out) const {
  NeighbourSink sink(config_.radius * config_.radius, out.neighbours, out.squared_distances);
  index_->tree.findNeighbors(sink, keypoint.data(), flann::SearchParams(flann::FLANN_CHECKS_UNLIMITED, 0.f, false));
  // FLANN's result order is fixed by the (deterministically built) tree and the query, so the sample
  // is reproducible without sorting the neighbours (a sort cost more than the search itself).
  int nearest = -1;
  float best = std::numeric_limits<float>::max();
  for (std::size_t i = 0; i < out.neighbours.size(); ++i) {
    const float d2 = out.squared_distances[i];
    if (d2 < best || (d2 == best && out.neighbours[i] < nearest)) {
      best = d2;
      nearest = out.neighbours[i];
    }
  }
  sample_patch_indices(out.neighbours, config_.points_per_patch, nearest, seed, out.sampled);
}

}  // namespace spherenet
