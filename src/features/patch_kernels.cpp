// SPDX-License-Identifier: BSD-3-Clause
// The portable build of the patch front end's loops (patch_kernels.hpp), and best(), which picks a build.
// patch_kernels_avx2.cpp repeats each loop with AVX2 intrinsics, operation for operation.
#include "features/patch_kernels.hpp"

#include <spherenet/points/cell_key.hpp>

#include "util/cpu_features.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace spherenet::patch_kernels {

// AVX2 (with FMA, as kernel_isa() counts it; these loops use no FMA).
bool has_avx2() { return kernel_isa() >= CpuIsa::Avx2; }

namespace {

std::size_t cell_keys(const float* xyz, std::size_t n, float inv, float limit, int* keys) {
  std::size_t outside = 0;
  for (std::size_t i = 0; i < 3 * n; i += 3) {
    const Point p(xyz[i], xyz[i + 1], xyz[i + 2]);
    const bool inside = std::abs(p.x() * inv) < limit && std::abs(p.y() * inv) < limit && std::abs(p.z() * inv) < limit;
    outside += !inside;
    const CellKey k = inside ? cell_key(p, inv) : CellKey{0, 0, 0};
    keys[i] = k.x, keys[i + 1] = k.y, keys[i + 2] = k.z;
  }
  return outside;
}

// Distances of a chunk first (a loop the compiler vectorises), then the ones inside kept.
std::size_t ball_run(const float* x, const float* y, const float* z, int first, int count, const float* q, float r2,
                     int* ids, float* d2) {
  constexpr int kChunk = 256;
  float chunk_d2[kChunk];
  const float qx = q[0], qy = q[1], qz = q[2];
  std::size_t kept = 0;
  for (int at = 0; at < count; at += kChunk) {
    const int m = std::min(kChunk, count - at);
    const int base = first + at;
    for (int i = 0; i < m; ++i) {
      const float dx = x[base + i] - qx, dy = y[base + i] - qy, dz = z[base + i] - qz;
      chunk_d2[i] = dx * dx + dy * dy + dz * dz;
    }
    for (int i = 0; i < m; ++i)
      if (chunk_d2[i] < r2) {
        ids[kept] = base + i;
        d2[kept++] = chunk_d2[i];
      }
  }
  return kept;
}

int nearest(const int* ids, const float* d2, std::size_t n) {
  int best_id = -1;
  float best = std::numeric_limits<float>::max();
  for (std::size_t i = 0; i < n; ++i)
    if (d2[i] < best || (d2[i] == best && ids[i] < best_id)) {
      best = d2[i];
      best_id = ids[i];
    }
  return best_id;
}

// Neighbours are read in blocks: first the float part (offsets, distances, weights) into a small buffer,
// then the double sums over four interleaved lanes (kept in vector registers), added into s at the end of
// the block. Split this way the sums keep their registers; padding entries have w = 0 and add exact zeros.
constexpr int kBlock = 64;
constexpr int kLanes = 4;

void add_block_in_lanes(LrfSums& s, int kept, float* w_f, float* qx_f, float* qy_f, float* qz_f) {
  const int padded = (kept + kLanes - 1) / kLanes * kLanes;
  for (int k = kept; k < padded; ++k) w_f[k] = qx_f[k] = qy_f[k] = qz_f[k] = 0.f;
  double a[10][kLanes] = {};
  for (int k = 0; k < padded; k += kLanes)
    for (int l = 0; l < kLanes; ++l) {
      const double w = w_f[k + l], qx = qx_f[k + l], qy = qy_f[k + l], qz = qz_f[k + l];
      const double wx = w * qx, wy = w * qy, wz = w * qz;
      a[0][l] += qx * wx;
      a[1][l] += qx * wy;
      a[2][l] += qy * wy;
      a[3][l] += qx * wz;
      a[4][l] += qy * wz;
      a[5][l] += qz * wz;
      a[6][l] += wx;
      a[7][l] += wy;
      a[8][l] += wz;
      a[9][l] += w;
    }
  for (int i = 0; i < 10; ++i) s.sum[i] += (a[i][0] + a[i][1]) + (a[i][2] + a[i][3]);
}

void lrf_sums(const float* xyz, const int* support, std::size_t n, const float* keypoint, float radius, LrfSums& s) {
  float qx_f[kBlock + kLanes], qy_f[kBlock + kLanes], qz_f[kBlock + kLanes], w_f[kBlock + kLanes];
  for (std::size_t first = 0; first < n; first += kBlock) {
    const int count = static_cast<int>(std::min<std::size_t>(kBlock, n - first));
    int kept = 0;
    for (int k = 0; k < count; ++k) {
      const float* p = xyz + 3 * static_cast<std::size_t>(support[first + static_cast<std::size_t>(k)]);
      const float qx = p[0] - keypoint[0], qy = p[1] - keypoint[1], qz = p[2] - keypoint[2];
      const float d = std::sqrt(qx * qx + (qy * qy + qz * qz));  // Eigen's norm() of a 3-vector, same order
      if (d > radius) continue;
      qx_f[kept] = qx;
      qy_f[kept] = qy;
      qz_f[kept] = qz;
      w_f[kept] = radius - d;  // paper eq. 3: nearer points weigh more
      ++kept;
    }
    add_block_in_lanes(s, kept, w_f, qx_f, qy_f, qz_f);
    s.used += kept;
  }
}

// atan(t) for t in [0, 1]: one reduction at tan(pi/8) (atan t = pi/4 + atan((t - 1) / (t + 1))), then
// the odd degree-9 minimax polynomial of the Cephes library's atanf (S. L. Moshier): |error| < 2e-7 rad,
// about 1e-6 of an angular bin. Branch-free, a few multiplies: no libm call.
inline float atan_unit(float t) {
  const bool reduced = t > 0.414213562f;
  const float v = (t - 1.f) / (t + 1.f);  // always computed: t + 1 >= 1, and the select stays branch-free
  const float u = reduced ? v : t;
  const float z = u * u;
  const float p = (((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z;
  return (reduced ? 0.785398163f : 0.f) + (u + u * p);
}

// Straight-line array code (no calls, selects instead of branches), which the compiler vectorises. The
// polar angle is atan2(rho, z) in [0, pi] (acos(z / r) without its cancellation near the poles), the
// azimuth atan2(y, x) mapped to [0, 2 pi], both through atan_unit on min / max of the two legs. Every
// division is done unconditionally on a safe denominator (a select after it); this file is built with
// -fno-math-errno -fno-trapping-math (CMakeLists.txt), which lets the compiler use vector square roots and
// divisions. Neither flag changes a computed value.
void polynomial_angles(const float* xyz, std::size_t n, float* r, float* theta, float* phi, unsigned char* on_axis) {
  constexpr std::size_t kMax = 64;
  float x[kMax], y[kMax], z[kMax], rho[kMax];
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = xyz[3 * i];
    y[i] = xyz[3 * i + 1];
    z[i] = xyz[3 * i + 2];
  }
  for (std::size_t i = 0; i < n; ++i) {
    rho[i] = std::sqrt(x[i] * x[i] + y[i] * y[i]);
    r[i] = std::sqrt(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]);
    const float az = std::abs(z[i]);
    const float hi = std::max(std::max(rho[i], az), 1e-30f);
    const float a0 = atan_unit(std::min(rho[i], az) / hi);
    const float a = rho[i] > az ? kHalfPi - a0 : a0;
    theta[i] = z[i] < 0.f ? kPi - a : a;
    const float ax = std::abs(x[i]), ay = std::abs(y[i]);
    const float h2 = std::max(std::max(ax, ay), 1e-30f);
    const float b0 = atan_unit(std::min(ax, ay) / h2);
    const float b1 = ay > ax ? kHalfPi - b0 : b0;
    const float b = x[i] < 0.f ? kPi - b1 : b1;
    phi[i] = y[i] < 0.f ? kTwoPi - b : b;
  }
  for (std::size_t i = 0; i < n; ++i) {
    on_axis[i] = rho[i] <= 1e-7f * std::max(r[i], 1e-12f);
    if (on_axis[i]) phi[i] = 0.f;
  }
}

// Two-bin linear interpolation along a clamped axis: u is the coordinate in units of the bin step,
// measured from the first bin centre. Outside the first/last centre the edge bin takes everything.
struct AxisVote {
  int i0, i1;
  float w0, w1;
};

inline AxisVote clamped_vote(float u, int n) {
  if (u <= 0.f || n == 1) return {0, 0, 1.f, 0.f};
  if (u >= static_cast<float>(n - 1)) return {n - 1, n - 1, 1.f, 0.f};
  const int i0 = static_cast<int>(u);
  const float f = u - static_cast<float>(i0);
  return {i0, i0 + 1, 1.f - f, f};
}

inline AxisVote circular_vote(float u, int n) {
  const float fl = std::floor(u);
  const float f = u - fl;
  int i0 = static_cast<int>(fl);
  // An azimuth in [0, 2 pi] gives u in [-0.5, n - 0.5]: at most one wrap, so the two integer divisions
  // of a modulo (most of this function's time) are only needed for other input.
  if (i0 < 0 || i0 >= n) {
    i0 %= n;
    if (i0 < 0) i0 += n;
  }
  return {i0, i0 + 1 == n ? 0 : i0 + 1, 1.f - f, f};
}

void vote(const float* r, const float* theta, const float* phi, const unsigned char* on_axis, std::size_t n,
          const VoteGrid& g, float* grid) {
  const int plane = g.n_theta * g.n_phi;
  for (std::size_t i = 0; i < n; ++i) {
    if (r[i] > g.radius) continue;
    const AxisVote vr = clamped_vote(r[i] / g.radius * g.n_r - 0.5f, g.n_r);
    const AxisVote vt = clamped_vote(theta[i] / kPi * g.n_theta - 0.5f, g.n_theta);
    const int rows[4] = {vr.i0 * plane + vt.i0 * g.n_phi, vr.i0 * plane + vt.i1 * g.n_phi,
                         vr.i1 * plane + vt.i0 * g.n_phi, vr.i1 * plane + vt.i1 * g.n_phi};
    const float wrt[4] = {vr.w0 * vt.w0, vr.w0 * vt.w1, vr.w1 * vt.w0, vr.w1 * vt.w1};
    // On the z axis the azimuth is undefined: spread evenly, which every rotation about z preserves.
    if (on_axis[i]) {
      const float share = 1.f / static_cast<float>(g.n_phi);
      for (int k = 0; k < 4; ++k) {
        if (wrt[k] == 0.f) continue;
        float* row = grid + rows[k];
        for (int p = 0; p < g.n_phi; ++p) row[p] += wrt[k] * share;
      }
      continue;
    }
    const AxisVote vp = circular_vote(phi[i] / kTwoPi * g.n_phi - 0.5f, g.n_phi);
    // No test for zero weights here: adding an exact 0 leaves a cell as it is, and the branch cost more.
    for (int k = 0; k < 4; ++k) {
      grid[rows[k] + vp.i0] += wrt[k] * vp.w0;
      grid[rows[k] + vp.i1] += wrt[k] * vp.w1;
    }
  }
}

}  // namespace

const Kernels& portable() {
  static const Kernels k{cell_keys, ball_run, nearest, lrf_sums, polynomial_angles, vote};
  return k;
}

const Kernels& best() { return has_avx2() ? avx2() : portable(); }

#if !defined(__x86_64__)
// Never called (has_avx2() is false): the portable loops stand in so that other CPUs link.
const Kernels& avx2() { return portable(); }
#endif

}  // namespace spherenet::patch_kernels
