// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The patch front end's inner loops (the cell index's cells, the ball query's distance test, the patch's nearest point,
// the LRF's sums, the voxeliser's angles and votes) in two builds: portable C++ (patch_kernels.cpp) and AVX2
// (patch_kernels_avx2.cpp, called only on a CPU that has it). The AVX2 file is compiled without FMA and
// its intrinsics round every product and sum as the portable loops do, in the same order, so both builds
// give the same bits: grids and descriptors do not depend on the CPU. Plain arrays only, for the reason
// native_kernels.hpp gives. Each entry point below picks the build itself.
#include <cstddef>

namespace spherenet::patch_kernels {

/// Points `first + i` (i < count) of the coordinate arrays x, y, z whose squared distance d2 to q,
/// computed as (dx dx + dy dy) + dz dz, is below r2: appended to ids and d2 (each with room for count
/// more); returns how many were appended.
std::size_t ball_run(const float* x, const float* y, const float* z, int first, int count, const float* q, float r2,
                     int* ids, float* d2);

/// The integer cells floor(p * inv) of n points (3 floats each) into keys (3 ints each); returns how many
/// points had a coordinate with |p * inv| not below `limit` (not finite included), whose keys are 0.
std::size_t cell_keys(const float* xyz, std::size_t n, float inv, float limit, int* keys);

/// The index with the smallest squared distance, the smallest index among equal ones; -1 when n == 0.
int nearest(const int* ids, const float* d2, std::size_t n);

/// The LRF's weighted sums (lrf.hpp) over neighbours within the radius, four interleaved partial sums
/// per block of 64 neighbours: lower triangle of sum w q q^T, sum w q, sum w (w = radius - |q|).
struct LrfSums {
  double m00 = 0.0, m10 = 0.0, m11 = 0.0, m20 = 0.0, m21 = 0.0, m22 = 0.0;
  double mx = 0.0, my = 0.0, mz = 0.0, weight = 0.0;
  long used = 0;
};
/// `xyz`: the cloud's points, 3 floats each; `support`: n indices into it.
void lrf_sums(const float* xyz, const int* support, std::size_t n, const float* keypoint, float radius, LrfSums& s);

/// The spherical grid the votes go into: n_r x n_theta x n_phi bins over a ball of `radius`.
struct VoteGrid {
  float radius;
  int n_r, n_theta, n_phi;
};

/// Spherical coordinates of n <= 64 points (3 floats each): r, the polar angle in [0, pi] and the azimuth
/// in [0, 2 pi] from a polynomial atan (spherical_voxelizer.cpp), azimuth 0 on the z axis (on_axis 1).
void polynomial_angles(const float* xyz, std::size_t n, float* r, float* theta, float* phi, unsigned char* on_axis);

/// Adds the trilinear votes of n points, in order, into `grid`; points beyond the radius are dropped and
/// points on the axis spread evenly over the azimuth.
void vote(const float* r, const float* theta, const float* phi, const unsigned char* on_axis, std::size_t n,
          const VoteGrid& g, float* grid);

/// The builds themselves, for the tests that compare them; has_avx2() says whether the AVX2 one may run.
namespace portable {
std::size_t cell_keys(const float* xyz, std::size_t n, float inv, float limit, int* keys);
std::size_t ball_run(const float* x, const float* y, const float* z, int first, int count, const float* q, float r2,
                     int* ids, float* d2);
int nearest(const int* ids, const float* d2, std::size_t n);
void lrf_sums(const float* xyz, const int* support, std::size_t n, const float* keypoint, float radius, LrfSums& s);
void polynomial_angles(const float* xyz, std::size_t n, float* r, float* theta, float* phi, unsigned char* on_axis);
void vote(const float* r, const float* theta, const float* phi, const unsigned char* on_axis, std::size_t n,
          const VoteGrid& g, float* grid);
}  // namespace portable
namespace avx2 {
std::size_t cell_keys(const float* xyz, std::size_t n, float inv, float limit, int* keys);
std::size_t ball_run(const float* x, const float* y, const float* z, int first, int count, const float* q, float r2,
                     int* ids, float* d2);
int nearest(const int* ids, const float* d2, std::size_t n);
void lrf_sums(const float* xyz, const int* support, std::size_t n, const float* keypoint, float radius, LrfSums& s);
void polynomial_angles(const float* xyz, std::size_t n, float* r, float* theta, float* phi, unsigned char* on_axis);
void vote(const float* r, const float* theta, const float* phi, const unsigned char* on_axis, std::size_t n,
          const VoteGrid& g, float* grid);
}  // namespace avx2
bool has_avx2();

}  // namespace spherenet::patch_kernels
