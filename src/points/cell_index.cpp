// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/points/cell_index.hpp>

#include <spherenet/points/cell_key.hpp>

#include "features/patch_kernels.hpp"
#include "points/radix_sort.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace spherenet {

namespace {

constexpr float kMaxCellCoordinate = static_cast<float>((1 << 20) - 2);

// What the distance test writes into before the kept points are copied out (one per thread): growing the
// caller's vectors to every candidate would zero-fill them first, about 200 KB a query at full resolution.
struct BallScratch {
  std::vector<int> ids;
  std::vector<float> d2;
  // Room for `more` after the first `used` entries (a resize keeps them; the vectors never shrink, so only
  // a query larger than every one before grows them).
  void make_room(std::size_t used, std::size_t more) {
    if (used + more <= ids.size()) return;
    ids.resize(used + more);
    d2.resize(used + more);
  }
};
thread_local BallScratch ball_scratch;

}  // namespace

struct CellIndex::Table {
  std::unordered_map<std::uint64_t, std::pair<int, int>> runs;  // packed cell -> [begin, end) in sorted order
};

CellIndex::CellIndex(const Points& cloud, float cell) : cell_(cell), table_(std::make_unique<Table>()) {
  if (cloud.empty()) throw InputError("CellIndex: empty cloud");
  if (!(cell > 0.f) || !std::isfinite(cell)) throw InputError("CellIndex: cell edge must be positive");
  const float inv = 1.f / cell;
  std::vector<CellKey> cells(cloud.size());
  static_assert(sizeof(CellKey) == 3 * sizeof(int));
  if (patch_kernels::best().cell_keys(cloud.front().data(), cloud.size(), inv, kMaxCellCoordinate, &cells.front().x) >
      0)
    throw InputError(
        "CellIndex: a point lies more than ~1e6 cells of this size from the origin (or is not finite); the "
        "reference patch front end (FrontEnd::Reference, --front-end reference) has no such limit");
  sort_by_cell(cloud, cells);
}

// Stable: inside a cell the points keep their input order, so the index is a function of the cloud. The order
// is pack()'s (x, then y, then z), by radix on the cells' offsets from their minimum (cell_order), which need
// fewer passes than the packed keys. Each offset is under 2^21 (the constructor's limit), so they always pack.
void CellIndex::sort_by_cell(const Points& cloud, const std::vector<CellKey>& cells) {
  std::vector<KeyedIndex> order;
  cell_order(
      cells.size(), [&](std::size_t i) { return cells[i]; }, order);
  original_.resize(cloud.size());
  sorted_.resize(cloud.size());
  xs_.resize(cloud.size());
  ys_.resize(cloud.size());
  zs_.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    original_[i] = static_cast<int>(order[i].index);
    const Point& p = cloud[order[i].index];
    sorted_[i] = p;
    xs_[i] = p.x();
    ys_[i] = p.y();
    zs_[i] = p.z();
  }
  for (std::size_t i = 0; i < cloud.size();) {
    std::size_t j = i + 1;
    while (j < cloud.size() && order[j].key == order[i].key) ++j;
    table_->runs.emplace(pack(cells[order[i].index]), std::make_pair(static_cast<int>(i), static_cast<int>(j)));
    i = j;
  }
}

CellIndex::~CellIndex() = default;

void CellIndex::ball(const Point& q, float radius, std::vector<int>& ids, std::vector<float>& squared_distances) const {
  ids.clear();
  squared_distances.clear();
  if (!(radius > 0.f)) return;
  const float inv = 1.f / cell_;
  const float r2 = radius * radius;
  const CellKey lo = cell_key(q - Point::Constant(radius), inv);
  const CellKey hi = cell_key(q + Point::Constant(radius), inv);
  // A cell whose box lies farther than the radius holds no point of the ball: skipped unread. A point's
  // cell is floor(p / cell) in float, so it may sit a rounding error outside its box; the reach below is
  // widened by far more than that (1e-4 of a cell and of the coordinates' size), so the ball is the same.
  const Eigen::Vector3f u = q * inv;
  const float slack = 1e-4f * (1.f + u.cwiseAbs().sum());
  const float reach = radius * inv * 1.0001f + slack;
  const auto gap = [](float at, std::int32_t c) {
    return std::max({0.f, static_cast<float>(c) - at, at - static_cast<float>(c) - 1.f});
  };
  BallScratch& scratch = ball_scratch;
  const patch_kernels::Kernels& kernels = patch_kernels::best();
  std::size_t kept = 0;
  for (std::int32_t cx = lo.x; cx <= hi.x; ++cx)
    for (std::int32_t cy = lo.y; cy <= hi.y; ++cy)
      for (std::int32_t cz = lo.z; cz <= hi.z; ++cz) {
        const float gx = gap(u.x(), cx), gy = gap(u.y(), cy), gz = gap(u.z(), cz);
        if (gx * gx + gy * gy + gz * gz > reach * reach) continue;
        const auto it = table_->runs.find(pack({cx, cy, cz}));
        if (it == table_->runs.end()) continue;
        const auto [begin, end] = it->second;
        scratch.make_room(kept, static_cast<std::size_t>(end - begin));
        kept += kernels.ball_run(xs_.data(), ys_.data(), zs_.data(), begin, end - begin, q.data(), r2,
                                 scratch.ids.data() + kept, scratch.d2.data() + kept);
      }
  ids.assign(scratch.ids.begin(), scratch.ids.begin() + static_cast<std::ptrdiff_t>(kept));
  squared_distances.assign(scratch.d2.begin(), scratch.d2.begin() + static_cast<std::ptrdiff_t>(kept));
}

}  // namespace spherenet
