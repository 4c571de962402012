// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The integer cell of a point on a uniform grid, packed into one 64-bit key: the one definition the cell
// index, MAC's coverage count and the synth voxel maps share.
#include <spherenet/types.hpp>

#include <cmath>
#include <cstdint>

namespace spherenet {

struct CellKey {
  std::int32_t x, y, z;
};

/// floor(p / cell) per axis, from the inverse of the cell edge.
inline CellKey cell_key(const Point& p, float inv_cell) {
  return {static_cast<std::int32_t>(std::floor(p.x() * inv_cell)),
          static_cast<std::int32_t>(std::floor(p.y() * inv_cell)),
          static_cast<std::int32_t>(std::floor(p.z() * inv_cell))};
}

/// 21 bits per axis, offset so that negatives pack: distinct for cell coordinates within +-2^20 (CellIndex
/// refuses clouds beyond that). Beyond it each axis wraps within its own 21 bits (the synth voxel maps rely
/// on that being deterministic), never into another axis.
inline std::uint64_t pack(const CellKey& k) {
  constexpr std::int64_t kOffset = 1 << 20;
  constexpr std::uint64_t kMask = (1u << 21) - 1;
  return ((static_cast<std::uint64_t>(k.x + kOffset) & kMask) << 42) |
         ((static_cast<std::uint64_t>(k.y + kOffset) & kMask) << 21) |
         (static_cast<std::uint64_t>(k.z + kOffset) & kMask);
}

}  // namespace spherenet
