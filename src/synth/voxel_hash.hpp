// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Private to src/synth: open-addressing hash map from integer voxel coordinates to a value. Much faster than
// std::unordered_map for the tens of millions of inserts a fragment fusion makes, and iteration order depends
// only on the insertion sequence (deterministic).
#include <spherenet/points/cell_key.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <vector>

namespace spherenet::synth {

/// Packs voxel coordinates (each within +-2^20 voxels) into one key; ~10 km at 1 cm voxels.
inline std::uint64_t voxel_key(int x, int y, int z) { return pack(CellKey{x, y, z}); }
inline std::uint64_t voxel_key(const Eigen::Vector3f& p, float inv_size) { return pack(cell_key(p, inv_size)); }

template <class Value>
class VoxelMap {
 public:
  explicit VoxelMap(std::size_t expected = 1024) { rehash(capacity_for(expected)); }
  /// Value for `key`, default-constructed on first access.
  Value& operator[](std::uint64_t key) {
    if (2 * (size_ + 1) > keys_.size()) rehash(2 * keys_.size());
    std::size_t i = slot(key);
    while (keys_[i] != kEmpty && keys_[i] != key) i = (i + 1) & mask_;
    if (keys_[i] == kEmpty) {
      keys_[i] = key;
      values_[i] = Value();
      order_.push_back(static_cast<std::uint32_t>(i));
      ++size_;
    }
    return values_[i];
  }
  const Value* find(std::uint64_t key) const {
    std::size_t i = slot(key);
    while (keys_[i] != kEmpty) {
      if (keys_[i] == key) return &values_[i];
      i = (i + 1) & mask_;
    }
    return nullptr;
  }
  std::size_t size() const { return size_; }
  /// Visits entries in insertion order.
  template <class Fn>
  void for_each(Fn&& fn) const {
    for (std::uint32_t i : order_) fn(keys_[i], values_[i]);
  }

 private:
  static constexpr std::uint64_t kEmpty = ~0ull;
  static std::size_t capacity_for(std::size_t n) {
    std::size_t c = 64;
    while (c < 2 * n) c *= 2;
    return c;
  }
  std::size_t slot(std::uint64_t k) const {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    return static_cast<std::size_t>(k) & mask_;
  }
  void rehash(std::size_t cap) {
    std::vector<std::uint64_t> old_keys;
    std::vector<Value> old_values;
    std::vector<std::uint32_t> old_order;
    old_keys.swap(keys_);
    old_values.swap(values_);
    old_order.swap(order_);
    keys_.assign(cap, kEmpty);
    values_.resize(cap);
    mask_ = cap - 1;
    size_ = 0;
    order_.reserve(cap / 2);
    for (std::uint32_t i : old_order) (*this)[old_keys[i]] = old_values[i];
  }
  std::vector<std::uint64_t> keys_;
  std::vector<Value> values_;
  std::vector<std::uint32_t> order_;
  std::size_t mask_ = 0, size_ = 0;
};

}  // namespace spherenet::synth
