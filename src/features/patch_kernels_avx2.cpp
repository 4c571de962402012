// SPDX-License-Identifier: BSD-3-Clause
// The AVX2 build of the patch front end's loops (patch_kernels.hpp): compiled with -mavx2 and without
// -mfma, so no product is fused into a sum, and written so that each lane does exactly the portable
// loop's operations in its order. Comparisons keep the portable code's sense, NaN included (std::max(a, b)
// is "a < b ? b : a", which a blend reproduces and max_ps would not for signed zeros). No Eigen or std
// templates here (native_kernels.hpp says why).
#include "features/patch_kernels.hpp"

#include <immintrin.h>

namespace spherenet::patch_kernels {
namespace {

// For each 8-bit mask, the lane order that moves the set lanes to the front (a compress by permute).
struct CompressTable {
  int lanes[256][8];
  constexpr CompressTable() : lanes() {
    for (int mask = 0; mask < 256; ++mask) {
      int k = 0;
      for (int l = 0; l < 8; ++l)
        if (mask & (1 << l)) lanes[mask][k++] = l;
      for (; k < 8; ++k) lanes[mask][k] = 0;
    }
  }
};
constexpr CompressTable kCompress{};

inline __m256i compress_order(int mask) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kCompress.lanes[mask]));
}

// std::max / std::min of the portable code, lane by lane.
inline __m256 max_std(__m256 a, __m256 b) { return _mm256_blendv_ps(a, b, _mm256_cmp_ps(a, b, _CMP_LT_OQ)); }
inline __m256 min_std(__m256 a, __m256 b) { return _mm256_blendv_ps(a, b, _mm256_cmp_ps(b, a, _CMP_LT_OQ)); }
inline __m256 abs_ps(__m256 x) { return _mm256_andnot_ps(_mm256_set1_ps(-0.f), x); }
inline __m256 select(__m256 mask, __m256 if_true, __m256 if_false) { return _mm256_blendv_ps(if_false, if_true, mask); }

// Points i..i+7 of an xyz array (3 floats each) as three registers x, y, z: three loads, then each
// coordinate's lanes blended from them and put in order.
inline void load_xyz8(const float* p, __m256& x, __m256& y, __m256& z) {
  const __m256 m0 = _mm256_loadu_ps(p), m1 = _mm256_loadu_ps(p + 8), m2 = _mm256_loadu_ps(p + 16);
  const __m256 bx = _mm256_blend_ps(_mm256_blend_ps(m0, m1, 0x92), m2, 0x24);  // 0 9 18 3 12 21 6 15
  const __m256 by = _mm256_blend_ps(_mm256_blend_ps(m0, m1, 0x24), m2, 0x49);  // 16 1 10 19 4 13 22 7
  const __m256 bz = _mm256_blend_ps(_mm256_blend_ps(m0, m1, 0x49), m2, 0x92);  // 8 17 2 11 20 5 14 23
  x = _mm256_permutevar8x32_ps(bx, _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5));
  y = _mm256_permutevar8x32_ps(by, _mm256_setr_epi32(1, 4, 7, 2, 5, 0, 3, 6));
  z = _mm256_permutevar8x32_ps(bz, _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
}

// The points of 8 indices of an xyz array as x, y, z registers: each point one masked 16-byte load (the
// mask keeps the load within the point, so the array's last point is safe), then a transpose.
inline void gather_xyz8(const float* xyz, const int* index, __m256& x, __m256& y, __m256& z) {
  const __m128i first3 = _mm_setr_epi32(-1, -1, -1, 0);
  __m128 p[8];
  for (int l = 0; l < 8; ++l) p[l] = _mm_maskload_ps(xyz + 3 * static_cast<long>(index[l]), first3);
  const __m256 r0 = _mm256_insertf128_ps(_mm256_castps128_ps256(p[0]), p[4], 1);  // x0 y0 z0 . | x4 y4 z4 .
  const __m256 r1 = _mm256_insertf128_ps(_mm256_castps128_ps256(p[1]), p[5], 1);
  const __m256 r2 = _mm256_insertf128_ps(_mm256_castps128_ps256(p[2]), p[6], 1);
  const __m256 r3 = _mm256_insertf128_ps(_mm256_castps128_ps256(p[3]), p[7], 1);
  const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);  // x0 x1 y0 y1, z0 z1 . .
  const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
  x = _mm256_shuffle_ps(t0, t2, 0x44);  // x0 x1 x2 x3 | x4 x5 x6 x7
  y = _mm256_shuffle_ps(t0, t2, 0xEE);
  z = _mm256_shuffle_ps(t1, t3, 0x44);
}

// Whether index[0..8) are index[0], index[0] + 1, ..., index[0] + 7.
inline bool consecutive8(const int* index) {
  const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index));
  const __m256i run = _mm256_add_epi32(_mm256_set1_epi32(index[0]), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  return _mm256_movemask_epi8(_mm256_cmpeq_epi32(v, run)) == -1;
}

std::size_t cell_keys(const float* xyz, std::size_t n, float inv, float limit, int* keys) {
  const __m256 iv = _mm256_set1_ps(inv), lim = _mm256_set1_ps(limit);
  std::size_t outside = 0;
  for (std::size_t i = 0; i < n; i += 8) {
    const std::size_t valid = n - i < 8 ? n - i : 8;
    __m256 v[3];
    if (valid == 8) {
      load_xyz8(xyz + 3 * i, v[0], v[1], v[2]);
    } else {
      float tail[24] = {};
      for (std::size_t k = 0; k < 3 * valid; ++k) tail[k] = xyz[3 * i + k];
      load_xyz8(tail, v[0], v[1], v[2]);
    }
    __m256 inside = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
    for (__m256& c : v) {
      c = _mm256_mul_ps(c, iv);
      inside = _mm256_and_ps(inside, _mm256_cmp_ps(abs_ps(c), lim, _CMP_LT_OQ));  // false for NaN, as there
    }
    alignas(32) int k[3][8];
    for (int a = 0; a < 3; ++a)
      _mm256_store_si256(reinterpret_cast<__m256i*>(k[a]),
                         _mm256_cvttps_epi32(_mm256_and_ps(inside, _mm256_floor_ps(v[a]))));
    const int bits = _mm256_movemask_ps(inside);
    for (std::size_t l = 0; l < valid; ++l) {
      outside += !((bits >> l) & 1);
      keys[3 * (i + l)] = k[0][l], keys[3 * (i + l) + 1] = k[1][l], keys[3 * (i + l) + 2] = k[2][l];
    }
  }
  return outside;
}

std::size_t ball_run(const float* x, const float* y, const float* z, int first, int count, const float* q, float r2,
                     int* ids, float* d2) {
  const __m256 qx = _mm256_set1_ps(q[0]), qy = _mm256_set1_ps(q[1]), qz = _mm256_set1_ps(q[2]);
  const __m256 r2v = _mm256_set1_ps(r2);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  std::size_t kept = 0;
  for (int i = 0; i < count; i += 8) {
    const int base = first + i;
    const int valid = count - i < 8 ? count - i : 8;
    __m256 dx, dy, dz;
    if (valid == 8) {
      dx = _mm256_sub_ps(_mm256_loadu_ps(x + base), qx);
      dy = _mm256_sub_ps(_mm256_loadu_ps(y + base), qy);
      dz = _mm256_sub_ps(_mm256_loadu_ps(z + base), qz);
    } else {
      alignas(32) float tx[8] = {}, ty[8] = {}, tz[8] = {};
      for (int l = 0; l < valid; ++l) tx[l] = x[base + l], ty[l] = y[base + l], tz[l] = z[base + l];
      dx = _mm256_sub_ps(_mm256_load_ps(tx), qx);
      dy = _mm256_sub_ps(_mm256_load_ps(ty), qy);
      dz = _mm256_sub_ps(_mm256_load_ps(tz), qz);
    }
    const __m256 dist =
        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
    const int mask = _mm256_movemask_ps(_mm256_cmp_ps(dist, r2v, _CMP_LT_OQ)) & ((1 << valid) - 1);
    if (mask == 0) continue;
    const __m256i order = compress_order(mask);
    const __m256i index = _mm256_add_epi32(_mm256_set1_epi32(base), iota);
    const int n = __builtin_popcount(static_cast<unsigned>(mask));
    if (valid == 8) {  // the caller's room for `count` more covers a full store at kept <= i
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(ids + kept), _mm256_permutevar8x32_epi32(index, order));
      _mm256_storeu_ps(d2 + kept, _mm256_permutevar8x32_ps(dist, order));
    } else {
      alignas(32) int ti[8];
      alignas(32) float td[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(ti), _mm256_permutevar8x32_epi32(index, order));
      _mm256_store_ps(td, _mm256_permutevar8x32_ps(dist, order));
      for (int l = 0; l < n; ++l)
        ids[kept + static_cast<std::size_t>(l)] = ti[l], d2[kept + static_cast<std::size_t>(l)] = td[l];
    }
    kept += static_cast<std::size_t>(n);
  }
  return kept;
}

int nearest(const int* ids, const float* d2, std::size_t n) {
  // The smallest distance first (exact: a minimum rounds nothing), then the smallest index that has it.
  constexpr float kMax = 3.402823466e38f;
  __m256 lowest = _mm256_set1_ps(kMax);
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) lowest = _mm256_min_ps(lowest, _mm256_loadu_ps(d2 + i));
  alignas(32) float lanes[8];
  _mm256_store_ps(lanes, lowest);
  float best = kMax;
  for (float v : lanes) best = v < best ? v : best;
  for (std::size_t k = i; k < n; ++k) best = d2[k] < best ? d2[k] : best;
  if (!(best < kMax)) return -1;  // as the portable loop: nothing below the float maximum, no neighbour
  const __m256 bv = _mm256_set1_ps(best);
  __m256i smallest = _mm256_set1_epi32(0x7fffffff);
  for (i = 0; i + 8 <= n; i += 8) {
    const __m256i id = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(ids + i));
    const __m256i hit = _mm256_castps_si256(_mm256_cmp_ps(_mm256_loadu_ps(d2 + i), bv, _CMP_EQ_OQ));
    smallest = _mm256_min_epi32(smallest, _mm256_blendv_epi8(_mm256_set1_epi32(0x7fffffff), id, hit));
  }
  alignas(32) int id_lanes[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(id_lanes), smallest);
  int best_id = 0x7fffffff;
  for (int v : id_lanes) best_id = v < best_id ? v : best_id;
  for (std::size_t k = i; k < n; ++k)
    if (d2[k] == best && ids[k] < best_id) best_id = ids[k];
  return best_id;
}

constexpr int kBlock = 64;

// The portable add_block_in_lanes with its four lanes as the four doubles of a register.
void add_block_in_lanes(LrfSums& s, int kept, float* w_f, float* qx_f, float* qy_f, float* qz_f) {
  const int padded = (kept + 3) / 4 * 4;
  for (int k = kept; k < padded; ++k) w_f[k] = qx_f[k] = qy_f[k] = qz_f[k] = 0.f;
  __m256d a[10];
  for (__m256d& v : a) v = _mm256_setzero_pd();
  for (int k = 0; k < padded; k += 4) {
    const __m256d w = _mm256_cvtps_pd(_mm_loadu_ps(w_f + k));
    const __m256d qx = _mm256_cvtps_pd(_mm_loadu_ps(qx_f + k));
    const __m256d qy = _mm256_cvtps_pd(_mm_loadu_ps(qy_f + k));
    const __m256d qz = _mm256_cvtps_pd(_mm_loadu_ps(qz_f + k));
    const __m256d wx = _mm256_mul_pd(w, qx), wy = _mm256_mul_pd(w, qy), wz = _mm256_mul_pd(w, qz);
    a[0] = _mm256_add_pd(a[0], _mm256_mul_pd(qx, wx));
    a[1] = _mm256_add_pd(a[1], _mm256_mul_pd(qx, wy));
    a[2] = _mm256_add_pd(a[2], _mm256_mul_pd(qy, wy));
    a[3] = _mm256_add_pd(a[3], _mm256_mul_pd(qx, wz));
    a[4] = _mm256_add_pd(a[4], _mm256_mul_pd(qy, wz));
    a[5] = _mm256_add_pd(a[5], _mm256_mul_pd(qz, wz));
    a[6] = _mm256_add_pd(a[6], wx);
    a[7] = _mm256_add_pd(a[7], wy);
    a[8] = _mm256_add_pd(a[8], wz);
    a[9] = _mm256_add_pd(a[9], w);
  }
  for (int i = 0; i < 10; ++i) {
    alignas(32) double l[4];
    _mm256_store_pd(l, a[i]);
    s.sum[i] += (l[0] + l[1]) + (l[2] + l[3]);
  }
}

void lrf_sums(const float* xyz, const int* support, std::size_t n, const float* keypoint, float radius, LrfSums& s) {
  alignas(32) float qx_f[kBlock + 8], qy_f[kBlock + 8], qz_f[kBlock + 8], w_f[kBlock + 8];
  const __m256 kx = _mm256_set1_ps(keypoint[0]), ky = _mm256_set1_ps(keypoint[1]), kz = _mm256_set1_ps(keypoint[2]);
  const __m256 rv = _mm256_set1_ps(radius);
  for (std::size_t first = 0; first < n; first += kBlock) {
    const int count = n - first < kBlock ? static_cast<int>(n - first) : kBlock;
    int kept = 0;
    for (int k = 0; k < count; k += 8) {
      const int valid = count - k < 8 ? count - k : 8;
      const int* index = support + first + static_cast<std::size_t>(k);
      __m256 px, py, pz;
      if (valid == 8 && consecutive8(index)) {  // most of a ball query's output: runs of the sorted cloud
        load_xyz8(xyz + 3 * static_cast<std::size_t>(index[0]), px, py, pz);
      } else {
        int tail[8] = {};  // a short last group repeats the first point in its unused lanes
        if (valid < 8)
          for (int l = 0; l < 8; ++l) tail[l] = index[l < valid ? l : 0];
        gather_xyz8(xyz, valid < 8 ? tail : index, px, py, pz);
      }
      const __m256 qx = _mm256_sub_ps(px, kx), qy = _mm256_sub_ps(py, ky), qz = _mm256_sub_ps(pz, kz);
      const __m256 d = _mm256_sqrt_ps(
          _mm256_add_ps(_mm256_mul_ps(qx, qx), _mm256_add_ps(_mm256_mul_ps(qy, qy), _mm256_mul_ps(qz, qz))));
      // Kept unless d > radius (the portable test, so a NaN distance is kept as there).
      const int mask = _mm256_movemask_ps(_mm256_cmp_ps(d, rv, _CMP_NGT_UQ)) & ((1 << valid) - 1);
      const __m256 w = _mm256_sub_ps(rv, d);
      const __m256i order = compress_order(mask);
      _mm256_storeu_ps(qx_f + kept, _mm256_permutevar8x32_ps(qx, order));
      _mm256_storeu_ps(qy_f + kept, _mm256_permutevar8x32_ps(qy, order));
      _mm256_storeu_ps(qz_f + kept, _mm256_permutevar8x32_ps(qz, order));
      _mm256_storeu_ps(w_f + kept, _mm256_permutevar8x32_ps(w, order));
      kept += __builtin_popcount(static_cast<unsigned>(mask));
    }
    add_block_in_lanes(s, kept, w_f, qx_f, qy_f, qz_f);
    s.used += kept;
  }
}

// The portable atan_unit, lane by lane.
inline __m256 atan_unit(__m256 t) {
  const __m256 one = _mm256_set1_ps(1.f);
  const __m256 reduced = _mm256_cmp_ps(t, _mm256_set1_ps(0.414213562f), _CMP_GT_OQ);
  const __m256 v = _mm256_div_ps(_mm256_sub_ps(t, one), _mm256_add_ps(t, one));
  const __m256 u = select(reduced, v, t);
  const __m256 z = _mm256_mul_ps(u, u);
  __m256 p = _mm256_sub_ps(_mm256_mul_ps(_mm256_set1_ps(8.05374449538e-2f), z), _mm256_set1_ps(1.38776856032e-1f));
  p = _mm256_add_ps(_mm256_mul_ps(p, z), _mm256_set1_ps(1.99777106478e-1f));
  p = _mm256_sub_ps(_mm256_mul_ps(p, z), _mm256_set1_ps(3.33329491539e-1f));
  p = _mm256_mul_ps(p, z);
  const __m256 base = select(reduced, _mm256_set1_ps(0.785398163f), _mm256_setzero_ps());
  return _mm256_add_ps(base, _mm256_add_ps(u, _mm256_mul_ps(u, p)));
}

void polynomial_angles(const float* xyz, std::size_t n, float* r, float* theta, float* phi, unsigned char* on_axis) {
  const __m256 zero = _mm256_setzero_ps(), tiny = _mm256_set1_ps(1e-30f);
  const __m256 half_pi = _mm256_set1_ps(kHalfPi), pi = _mm256_set1_ps(kPi), two_pi = _mm256_set1_ps(kTwoPi);
  for (std::size_t i = 0; i < n; i += 8) {
    const std::size_t valid = n - i < 8 ? n - i : 8;
    __m256 x, y, z;
    if (valid == 8) {
      load_xyz8(xyz + 3 * i, x, y, z);
    } else {
      float tail[24] = {};
      for (std::size_t k = 0; k < 3 * valid; ++k) tail[k] = xyz[3 * i + k];
      load_xyz8(tail, x, y, z);
    }
    const __m256 xy2 = _mm256_add_ps(_mm256_mul_ps(x, x), _mm256_mul_ps(y, y));
    const __m256 rho = _mm256_sqrt_ps(xy2);
    const __m256 rr = _mm256_sqrt_ps(_mm256_add_ps(xy2, _mm256_mul_ps(z, z)));
    const __m256 az = abs_ps(z);
    const __m256 hi = max_std(max_std(rho, az), tiny);
    const __m256 a0 = atan_unit(_mm256_div_ps(min_std(rho, az), hi));
    const __m256 a = select(_mm256_cmp_ps(rho, az, _CMP_GT_OQ), _mm256_sub_ps(half_pi, a0), a0);
    const __m256 th = select(_mm256_cmp_ps(z, zero, _CMP_LT_OQ), _mm256_sub_ps(pi, a), a);
    const __m256 ax = abs_ps(x), ay = abs_ps(y);
    const __m256 h2 = max_std(max_std(ax, ay), tiny);
    const __m256 b0 = atan_unit(_mm256_div_ps(min_std(ax, ay), h2));
    const __m256 b1 = select(_mm256_cmp_ps(ay, ax, _CMP_GT_OQ), _mm256_sub_ps(half_pi, b0), b0);
    const __m256 b = select(_mm256_cmp_ps(x, zero, _CMP_LT_OQ), _mm256_sub_ps(pi, b1), b1);
    const __m256 ph = select(_mm256_cmp_ps(y, zero, _CMP_LT_OQ), _mm256_sub_ps(two_pi, b), b);
    const __m256 axis =
        _mm256_cmp_ps(rho, _mm256_mul_ps(_mm256_set1_ps(1e-7f), max_std(rr, _mm256_set1_ps(1e-12f))), _CMP_LE_OQ);
    alignas(32) float tr[8], tt[8], tp[8];
    _mm256_store_ps(tr, rr);
    _mm256_store_ps(tt, th);
    _mm256_store_ps(tp, _mm256_andnot_ps(axis, ph));
    const int axis_bits = _mm256_movemask_ps(axis);
    for (std::size_t l = 0; l < valid; ++l) {
      r[i + l] = tr[l], theta[i + l] = tt[l], phi[i + l] = tp[l];
      on_axis[i + l] = static_cast<unsigned char>((axis_bits >> l) & 1);
    }
  }
}

// The portable clamped_vote of 8 coordinates: bins i0, i1 and weights w0, w1.
struct AxisVotes {
  __m256i i0, i1;
  __m256 w0, w1;
};

AxisVotes clamped_votes(__m256 u, int n) {
  const __m256 one = _mm256_set1_ps(1.f);
  const __m256i last = _mm256_set1_epi32(n - 1);
  __m256 low = _mm256_cmp_ps(u, _mm256_setzero_ps(), _CMP_LE_OQ);
  if (n == 1) low = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
  const __m256 high = _mm256_andnot_ps(low, _mm256_cmp_ps(u, _mm256_set1_ps(static_cast<float>(n - 1)), _CMP_GE_OQ));
  const __m256 edge = _mm256_or_ps(low, high);
  const __m256i i = _mm256_cvttps_epi32(select(edge, _mm256_setzero_ps(), u));
  const __m256 f = _mm256_sub_ps(u, _mm256_cvtepi32_ps(i));
  const __m256i lo = _mm256_castps_si256(low), hi = _mm256_castps_si256(high);
  AxisVotes v;
  v.i0 = _mm256_blendv_epi8(_mm256_blendv_epi8(i, last, hi), _mm256_setzero_si256(), lo);
  v.i1 = _mm256_blendv_epi8(_mm256_blendv_epi8(_mm256_add_epi32(i, _mm256_set1_epi32(1)), last, hi),
                            _mm256_setzero_si256(), lo);
  v.w0 = select(edge, one, _mm256_sub_ps(one, f));
  v.w1 = select(edge, _mm256_setzero_ps(), f);
  return v;
}

// The portable circular_vote of 8 coordinates; false when a bin needs more than one wrap (the caller then
// takes those points one at a time).
bool circular_votes(__m256 u, int n, AxisVotes& v) {
  const __m256 fl = _mm256_floor_ps(u);
  const __m256 f = _mm256_sub_ps(u, fl);
  const __m256i nv = _mm256_set1_epi32(n);
  __m256i i = _mm256_cvttps_epi32(fl);
  const __m256i below = _mm256_cmpgt_epi32(_mm256_setzero_si256(), i);
  const __m256i above = _mm256_cmpgt_epi32(i, _mm256_set1_epi32(n - 1));
  i = _mm256_add_epi32(i, _mm256_and_si256(below, nv));
  i = _mm256_sub_epi32(i, _mm256_and_si256(above, nv));
  const __m256i still_out =
      _mm256_or_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), i), _mm256_cmpgt_epi32(i, _mm256_set1_epi32(n - 1)));
  if (!_mm256_testz_si256(still_out, still_out)) return false;
  const __m256i next = _mm256_add_epi32(i, _mm256_set1_epi32(1));
  v.i0 = i;
  v.i1 = _mm256_andnot_si256(_mm256_cmpeq_epi32(next, nv), next);
  v.w0 = _mm256_sub_ps(_mm256_set1_ps(1.f), f);
  v.w1 = f;
  return true;
}

void vote(const float* r, const float* theta, const float* phi, const unsigned char* on_axis, std::size_t n,
          const VoteGrid& g, float* grid) {
  const int plane = g.n_theta * g.n_phi;
  const __m256 radius = _mm256_set1_ps(g.radius), half = _mm256_set1_ps(0.5f);
  const __m256i plane_v = _mm256_set1_epi32(plane), row_v = _mm256_set1_epi32(g.n_phi);
  const __m256 n_r = _mm256_set1_ps(static_cast<float>(g.n_r)), n_theta = _mm256_set1_ps(static_cast<float>(g.n_theta));
  const __m256 n_phi = _mm256_set1_ps(static_cast<float>(g.n_phi));
  for (std::size_t i = 0; i < n; i += 8) {
    const std::size_t valid = n - i < 8 ? n - i : 8;
    __m256 rv, tv, pv;
    if (valid == 8) {
      rv = _mm256_loadu_ps(r + i), tv = _mm256_loadu_ps(theta + i), pv = _mm256_loadu_ps(phi + i);
    } else {
      alignas(32) float tr[8] = {}, tt[8] = {}, tp[8] = {};
      for (std::size_t l = 0; l < valid; ++l) tr[l] = r[i + l], tt[l] = theta[i + l], tp[l] = phi[i + l];
      rv = _mm256_load_ps(tr), tv = _mm256_load_ps(tt), pv = _mm256_load_ps(tp);
    }
    const __m256 ur = _mm256_sub_ps(_mm256_mul_ps(_mm256_div_ps(rv, radius), n_r), half);
    const __m256 ut = _mm256_sub_ps(_mm256_mul_ps(_mm256_div_ps(tv, _mm256_set1_ps(kPi)), n_theta), half);
    const __m256 up = _mm256_sub_ps(_mm256_mul_ps(_mm256_div_ps(pv, _mm256_set1_ps(kTwoPi)), n_phi), half);
    const int outside = _mm256_movemask_ps(_mm256_cmp_ps(rv, radius, _CMP_GT_OQ));
    AxisVotes vp;
    bool axis_any = false;
    for (std::size_t l = 0; l < valid; ++l) axis_any = axis_any || on_axis[i + l];
    if (axis_any || !circular_votes(up, g.n_phi, vp)) {  // rare: the portable loop, point by point
      portable().vote(r + i, theta + i, phi + i, on_axis + i, valid, g, grid);
      continue;
    }
    const AxisVotes vr = clamped_votes(ur, g.n_r), vt = clamped_votes(ut, g.n_theta);
    const __m256i r0 = _mm256_mullo_epi32(vr.i0, plane_v), r1 = _mm256_mullo_epi32(vr.i1, plane_v);
    const __m256i t0 = _mm256_mullo_epi32(vt.i0, row_v), t1 = _mm256_mullo_epi32(vt.i1, row_v);
    const __m256i rows[4] = {_mm256_add_epi32(r0, t0), _mm256_add_epi32(r0, t1), _mm256_add_epi32(r1, t0),
                             _mm256_add_epi32(r1, t1)};
    const __m256 wrt[4] = {_mm256_mul_ps(vr.w0, vt.w0), _mm256_mul_ps(vr.w0, vt.w1), _mm256_mul_ps(vr.w1, vt.w0),
                           _mm256_mul_ps(vr.w1, vt.w1)};
    alignas(32) int cell[8][8];  // [k: row, then i0 / i1][lane]
    alignas(32) float weight[8][8];
    for (std::size_t k = 0; k < 4; ++k) {
      _mm256_store_si256(reinterpret_cast<__m256i*>(cell[2 * k]), _mm256_add_epi32(rows[k], vp.i0));
      _mm256_store_si256(reinterpret_cast<__m256i*>(cell[2 * k + 1]), _mm256_add_epi32(rows[k], vp.i1));
      _mm256_store_ps(weight[2 * k], _mm256_mul_ps(wrt[k], vp.w0));
      _mm256_store_ps(weight[2 * k + 1], _mm256_mul_ps(wrt[k], vp.w1));
    }
    for (std::size_t l = 0; l < valid; ++l) {
      if (outside & (1 << l)) continue;
      for (int c = 0; c < 8; ++c) grid[cell[c][l]] += weight[c][l];
    }
  }
}

}  // namespace

const Kernels& avx2() {
  static const Kernels k{cell_keys, ball_run, nearest, lrf_sums, polynomial_angles, vote};
  return k;
}

}  // namespace spherenet::patch_kernels
