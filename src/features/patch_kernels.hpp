// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The patch front end's inner loops (the cell index's cells, the ball query's distance test, the patch's
// nearest point, the LRF's sums, the voxeliser's angles and votes) in two builds: portable C++
// (patch_kernels.cpp) and AVX2 (patch_kernels_avx2.cpp, called only on a CPU that has it). The AVX2 file is
// compiled without FMA and its intrinsics round every product and sum as the portable loops do, in the same
// order, so both builds give the same bits: grids and descriptors do not depend on the CPU. Plain arrays
// only, for the reason native_kernels.hpp gives.
#include <cstddef>

namespace spherenet::patch_kernels {

inline constexpr float kPi = 3.14159265358979323846f;
inline constexpr float kTwoPi = 6.28318530717958647692f;
inline constexpr float kHalfPi = 1.57079632679489661923f;

/// The LRF's weighted sums (lrf.hpp) over neighbours within the radius: sum w q q^T (lower triangle: m00, m10,
/// m11, m20, m21, m22), sum w q (x, y, z) and sum w, w = radius - |q|, in that order in `sum`.
struct LrfSums {
  double sum[10] = {};
  long used = 0;
};

/// The spherical grid the votes go into: n_r x n_theta x n_phi bins over a ball of `radius`.
struct VoteGrid {
  float radius;
  int n_r, n_theta, n_phi;
};

/// One build of the loops.
struct Kernels {
  /// The integer cells floor(p * inv) of n points (3 floats each) into keys (3 ints each); returns how many
  /// points had a coordinate with |p * inv| not below `limit` (not finite included), whose keys are 0.
  std::size_t (*cell_keys)(const float* xyz, std::size_t n, float inv, float limit, int* keys);
  /// Points `first + i` (i < count) of the coordinate arrays x, y, z whose squared distance d2 to q,
  /// computed as (dx dx + dy dy) + dz dz, is below r2: appended to ids and d2 (each with room for count
  /// more); returns how many were appended.
  std::size_t (*ball_run)(const float* x, const float* y, const float* z, int first, int count, const float* q,
                          float r2, int* ids, float* d2);
  /// The index with the smallest squared distance, the smallest index among equal ones; -1 when n == 0.
  int (*nearest)(const int* ids, const float* d2, std::size_t n);
  /// Adds to s the sums over the n neighbours `support` (indices into xyz, 3 floats a point) within the
  /// radius of the keypoint, four interleaved partial sums per block of 64 neighbours.
  void (*lrf_sums)(const float* xyz, const int* support, std::size_t n, const float* keypoint, float radius,
                   LrfSums& s);
  /// Spherical coordinates of n <= 64 points (3 floats each): r, the polar angle in [0, pi] and the azimuth
  /// in [0, 2 pi] from a polynomial atan (Cephes' atanf), azimuth 0 on the z axis (on_axis 1).
  void (*polynomial_angles)(const float* xyz, std::size_t n, float* r, float* theta, float* phi,
                            unsigned char* on_axis);
  /// Adds the trilinear votes of n points, in order, into `grid`; points beyond the radius are dropped and
  /// points on the axis spread evenly over the azimuth.
  void (*vote)(const float* r, const float* theta, const float* phi, const unsigned char* on_axis, std::size_t n,
               const VoteGrid& g, float* grid);
};

const Kernels& portable();
/// The AVX2 build; call only where has_avx2() (on CPUs other than x86-64 it is the portable one).
const Kernels& avx2();
bool has_avx2();
/// avx2() where the CPU has AVX2, else portable().
const Kernels& best();

}  // namespace spherenet::patch_kernels
