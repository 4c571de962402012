// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// A stable LSD radix sort of (key, index) pairs, for the grids that order a cloud by cell (voxel_grid,
// cell_index): a few linear passes over 16 bytes a point, where a comparison sort of a full-resolution
// fragment takes several times as long.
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

}  // namespace spherenet
