// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A uniform-grid index for fixed-radius ball queries: the cloud is copied once, sorted by cell, so a
// query reads a few contiguous runs of points instead of chasing a kd-tree's scattered indices. Built
// for the patch front end, where every query has the same radius and returns thousands of points.
#include <spherenet/points/cell_key.hpp>
#include <spherenet/types.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace spherenet {

class CellIndex {
 public:
  /// Indexes `cloud` with cubic cells of edge `cell` (> 0); InputError for an empty cloud, a bad cell
  /// edge, or one so small that cell coordinates would overflow.
  CellIndex(const Points& cloud, float cell);
  ~CellIndex();
  CellIndex(const CellIndex&) = delete;
  CellIndex& operator=(const CellIndex&) = delete;

  /// Every point strictly within `radius` of q, as positions in sorted() (cell by cell, in a fixed
  /// order: the result depends only on the cloud, q and radius), with its squared distance.
  void ball(const Point& q, float radius, std::vector<int>& ids, std::vector<float>& squared_distances) const;

  /// The cloud in cell order; original(i) is the index in the input cloud of sorted()[i].
  const Points& sorted() const { return sorted_; }
  int original(int i) const { return original_[static_cast<std::size_t>(i)]; }
  float cell() const { return cell_; }

 private:
  void sort_by_cell(const Points& cloud, const std::vector<CellKey>& cells);
  struct Table;
  float cell_;
  Points sorted_;
  std::vector<float> xs_, ys_, zs_;  // sorted_ again as separate arrays: the distance test vectorises
  std::vector<int> original_;
  std::unique_ptr<Table> table_;
};

}  // namespace spherenet
