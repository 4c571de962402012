// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A stable LSD radix sort of (key, index) pairs, and the order of a cloud's points by grid cell built on it, for
// the grids that order a cloud by cell (voxel_grid, cell_index): a few linear passes over 16 bytes a point,
// where a comparison sort of a full-resolution fragment takes several times as long.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace spherenet {

struct KeyedIndex {
  std::uint64_t key;
  std::uint32_t index;
};

/// Sorts `a` by the low `bits` bits of key (higher bits must be zero), keeping the input order of equal keys.
inline void radix_sort(std::vector<KeyedIndex>& a, int bits) {
  constexpr int kDigitBits = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kDigitBits;
  std::vector<KeyedIndex> b(a.size());
  std::vector<std::size_t> start(kBuckets + 1);
  for (int shift = 0; shift < bits; shift += kDigitBits) {
    std::fill(start.begin(), start.end(), 0);
    for (const KeyedIndex& p : a) ++start[((p.key >> shift) & (kBuckets - 1)) + 1];
    for (std::size_t d = 0; d < kBuckets; ++d) start[d + 1] += start[d];
    for (const KeyedIndex& p : a) b[start[(p.key >> shift) & (kBuckets - 1)]++] = p;
    a.swap(b);
  }
}

/// Bits needed for the values 0..range.
inline int bit_width(std::uint64_t range) {
  int bits = 0;
  while (bits < 64 && (range >> bits) != 0) ++bits;
  return bits;
}

/// The n items in the order of their integer cells (x, then y, then z; cell_of(i) returns anything with
/// integer members x, y and z), items of one cell in index order: the cells' offsets from their minimum,
/// packed into one key, radix-sorted. Equal keys are equal cells. False (order untouched) where the offsets
/// need more than 64 bits.
template <class CellOf>
bool cell_order(std::size_t n, const CellOf& cell_of, std::vector<KeyedIndex>& order) {
  if (n == 0) {
    order.clear();
    return true;
  }
  auto lo = cell_of(0), hi = lo;
  for (std::size_t i = 1; i < n; ++i) {
    const auto c = cell_of(i);
    lo.x = std::min(lo.x, c.x), lo.y = std::min(lo.y, c.y), lo.z = std::min(lo.z, c.z);
    hi.x = std::max(hi.x, c.x), hi.y = std::max(hi.y, c.y), hi.z = std::max(hi.z, c.z);
  }
  const auto offset = [](std::int64_t v, std::int64_t from) {
    return static_cast<std::uint64_t>(v) - static_cast<std::uint64_t>(from);
  };
  const int bx = bit_width(offset(hi.x, lo.x)), by = bit_width(offset(hi.y, lo.y)), bz = bit_width(offset(hi.z, lo.z));
  if (bx + by + bz > 64) return false;
  order.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = cell_of(i);
    const std::uint64_t x = offset(c.x, lo.x), y = offset(c.y, lo.y), z = offset(c.z, lo.z);
    order[i] = {(bx ? x << (by + bz) : 0) | (by ? y << bz : 0) | z, static_cast<std::uint32_t>(i)};
  }
  radix_sort(order, bx + by + bz);
  return true;
}

}  // namespace spherenet
