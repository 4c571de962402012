// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The project's one random generator and its seeding helpers. Every random choice derives from a user
// seed and a stream id (keypoint index, fragment id, ...), so results do not depend on thread scheduling,
// and every draw is our own arithmetic: std:: distributions are implementation defined, so they would
// give different clouds, noise and training data with another standard library.
// (Keypoint and patch sampling draw from std::mt19937_64 with their own integer arithmetic: that engine's
// output is fixed by the C++ standard, so they are portable too, and every published number depends on
// their exact draws; new code uses Rng.)
#include <cmath>
#include <cstdint>

namespace spherenet {

/// SplitMix64 finaliser: a well-mixed 64-bit value from a seed and a stream id.
inline std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// SplitMix64 stream; cheap to construct, so every fragment / frame / pixel can own one.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi] (inclusive).
  int integer(int lo, int hi) { return lo + static_cast<int>(uniform() * (hi - lo + 1)); }
  bool chance(double p) { return uniform() < p; }
  /// Standard normal (Box-Muller, one value per call; simplicity over speed).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  std::uint64_t state_;
};

/// Stateless per-item uniform / normal, so per-pixel noise does not depend on thread scheduling.
inline double hash_uniform(std::uint64_t seed, std::uint64_t item) {
  return static_cast<double>(mix_seed(seed, item) >> 11) * (1.0 / 9007199254740992.0);
}
inline double hash_normal(std::uint64_t seed, std::uint64_t item) {
  const double u1 = 1.0 - hash_uniform(seed, 2 * item);
  const double u2 = hash_uniform(seed, 2 * item + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace spherenet
