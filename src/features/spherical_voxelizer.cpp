// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/spherical_voxelizer.hpp>

#include <algorithm>
#include <cmath>

namespace spherenet {

void VoxelConfig::validate() const {
  if (!(radius > 0.f)) throw InputError("voxel config: radius must be positive");
  if (n_r <= 0 || n_theta <= 0 || n_phi <= 0) throw InputError("voxel config: bin counts must be positive");
  if (msf && n_r % 3 != 0) throw InputError("voxel config: MSF needs n_r divisible by 3");
}

SphericalVoxelizer::SphericalVoxelizer(VoxelConfig config, Angles angles) : config_(config), angles_(angles) {
  config_.validate();
}

namespace {

constexpr float kTwoPi = 6.28318530717958647692f;
constexpr float kPi = 3.14159265358979323846f;
constexpr float kHalfPi = 1.57079632679489661923f;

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

}  // namespace

SphericalVoxelizer::Spherical SphericalVoxelizer::spherical(const Point& q) const {
  Spherical s;
  s.r = q.norm();
  const float rho = std::sqrt(q.x() * q.x() + q.y() * q.y());
  // On the z axis the azimuth is undefined (vote() spreads it evenly).
  s.on_axis = rho <= 1e-7f * std::max(s.r, 1e-12f);
  s.phi = 0.f;
  s.theta = s.r > 0.f ? std::acos(std::clamp(q.z() / s.r, -1.f, 1.f)) : 0.f;
  if (!s.on_axis) {
    s.phi = std::atan2(q.y(), q.x());
    if (s.phi < 0.f) s.phi += kTwoPi;
  }
  return s;
}

void SphericalVoxelizer::vote(const Spherical& s, float* grid) const {
  const VoxelConfig& c = config_;
  if (s.r > c.radius) return;
  const AxisVote vr = clamped_vote(s.r / c.radius * c.n_r - 0.5f, c.n_r);
  const AxisVote vt = clamped_vote(s.theta / kPi * c.n_theta - 0.5f, c.n_theta);
  const int plane = c.n_theta * c.n_phi;
  const int rows[4] = {vr.i0 * plane + vt.i0 * c.n_phi, vr.i0 * plane + vt.i1 * c.n_phi,
                       vr.i1 * plane + vt.i0 * c.n_phi, vr.i1 * plane + vt.i1 * c.n_phi};
  const float wrt[4] = {vr.w0 * vt.w0, vr.w0 * vt.w1, vr.w1 * vt.w0, vr.w1 * vt.w1};

  // On the z axis the azimuth is undefined: spread evenly, which every rotation about z preserves.
  if (s.on_axis) {
    const float share = 1.f / static_cast<float>(c.n_phi);
    for (int k = 0; k < 4; ++k) {
      if (wrt[k] == 0.f) continue;
      float* row = grid + rows[k];
      for (int p = 0; p < c.n_phi; ++p) row[p] += wrt[k] * share;
    }
    return;
  }
  const AxisVote vp = circular_vote(s.phi / kTwoPi * c.n_phi - 0.5f, c.n_phi);
  // No test for zero weights here: adding an exact 0 leaves a cell as it is, and the branch cost more.
  for (int k = 0; k < 4; ++k) {
    grid[rows[k] + vp.i0] += wrt[k] * vp.w0;
    grid[rows[k] + vp.i1] += wrt[k] * vp.w1;
  }
}

// Polynomial angles for a block of points as straight-line array code (no calls, selects instead of
// branches), which the compiler vectorises; r, rho and the axis rule are spherical()'s. The polar angle is
// atan2(rho, z) in [0, pi] (acos(z / r) without its cancellation near the poles), the azimuth atan2(y, x)
// mapped to [0, 2 pi], both through atan_unit on min / max of the two legs.
void SphericalVoxelizer::polynomial_block(const Point* q, std::size_t count, Spherical* out) {
  constexpr std::size_t kMax = 64;
  float x[kMax], y[kMax], z[kMax], r[kMax], rho[kMax], theta[kMax], phi[kMax];
  for (std::size_t i = 0; i < count; ++i) {
    x[i] = q[i].x();
    y[i] = q[i].y();
    z[i] = q[i].z();
  }
  // Every division is done unconditionally on a safe denominator (a select after it), so the loop has
  // no branch; this file is built with -fno-math-errno -fno-trapping-math (CMakeLists.txt), which lets
  // the compiler use vector square roots and divisions. Neither flag changes a computed value.
  for (std::size_t i = 0; i < count; ++i) {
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
  for (std::size_t i = 0; i < count; ++i) {
    const bool on_axis = rho[i] <= 1e-7f * std::max(r[i], 1e-12f);
    out[i] = {r[i], theta[i], on_axis ? 0.f : phi[i], on_axis};
  }
}

void SphericalVoxelizer::voxelize(const Points& local, float* out, float* scratch) const {
  const VoxelConfig& c = config_;
  const int full = c.n_r * c.n_theta * c.n_phi;
  float* grid = c.msf ? scratch : out;
  if (grid == nullptr) throw std::invalid_argument("SphericalVoxelizer: MSF needs a scratch buffer");
  std::fill(grid, grid + full, 0.f);
  // The spherical coordinates of a block of points first, then their votes: the libm calls of
  // different points overlap (one point's chain of square roots, divisions, acos and atan2 was most of
  // the time). Each point's arithmetic and the order of the votes are unchanged: grids are bit for bit
  // those of one loop.
  constexpr std::size_t kBlock = 64;
  Spherical block[kBlock];
  for (std::size_t first = 0; first < local.size(); first += kBlock) {
    const std::size_t count = std::min(kBlock, local.size() - first);
    if (angles_ == Angles::Polynomial)
      polynomial_block(local.data() + first, count, block);
    else
      for (std::size_t i = 0; i < count; ++i) block[i] = spherical(local[first + i]);
    for (std::size_t i = 0; i < count; ++i) vote(block[i], grid);
  }
  if (!c.msf) return;
  // Multiscale fusion: the same sphere seen with 1-, 2- and 3-bin radial shells (inner third, inner
  // two thirds, whole sphere), so densities and scales mix in one input.
  const int plane = c.n_theta * c.n_phi;
  const int n_out = c.n_r / 3;
  for (int ch = 0; ch < 3; ++ch) {
    const int width = ch + 1;
    for (int i = 0; i < n_out; ++i) {
      float* dst = out + (ch * n_out + i) * plane;
      std::fill(dst, dst + plane, 0.f);
      for (int b = 0; b < width; ++b) {
        const float* src = grid + (i * width + b) * plane;
        for (int k = 0; k < plane; ++k) dst[k] += src[k];
      }
    }
  }
}

std::vector<float> SphericalVoxelizer::voxelize(const Points& local) const {
  std::vector<float> out(static_cast<std::size_t>(config_.grid_size()));
  std::vector<float> scratch(config_.msf ? static_cast<std::size_t>(config_.n_r * config_.n_theta * config_.n_phi) : 0);
  voxelize(local, out.data(), scratch.empty() ? nullptr : scratch.data());
  return out;
}

}  // namespace spherenet
