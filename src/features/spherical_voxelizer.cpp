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

SphericalVoxelizer::SphericalVoxelizer(VoxelConfig config) : config_(config) { config_.validate(); }

namespace {

constexpr float kTwoPi = 6.28318530717958647692f;
constexpr float kPi = 3.14159265358979323846f;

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
  int i0 = static_cast<int>(fl) % n;
  if (i0 < 0) i0 += n;
  return {i0, (i0 + 1) % n, 1.f - f, f};
}

}  // namespace

void SphericalVoxelizer::vote(const Point& q, float* grid) const {
  const VoxelConfig& c = config_;
  const float r = q.norm();
  if (r > c.radius) return;
  const AxisVote vr = clamped_vote(r / c.radius * c.n_r - 0.5f, c.n_r);
  const float rho = std::sqrt(q.x() * q.x() + q.y() * q.y());
  const float theta = r > 0.f ? std::acos(std::clamp(q.z() / r, -1.f, 1.f)) : 0.f;
  const AxisVote vt = clamped_vote(theta / kPi * c.n_theta - 0.5f, c.n_theta);
  const int plane = c.n_theta * c.n_phi;
  const int rows[4] = {vr.i0 * plane + vt.i0 * c.n_phi, vr.i0 * plane + vt.i1 * c.n_phi,
                       vr.i1 * plane + vt.i0 * c.n_phi, vr.i1 * plane + vt.i1 * c.n_phi};
  const float wrt[4] = {vr.w0 * vt.w0, vr.w0 * vt.w1, vr.w1 * vt.w0, vr.w1 * vt.w1};

  // On the z axis the azimuth is undefined: spread evenly, which every rotation about z preserves.
  if (rho <= 1e-7f * std::max(r, 1e-12f)) {
    const float share = 1.f / static_cast<float>(c.n_phi);
    for (int k = 0; k < 4; ++k) {
      if (wrt[k] == 0.f) continue;
      float* row = grid + rows[k];
      for (int p = 0; p < c.n_phi; ++p) row[p] += wrt[k] * share;
    }
    return;
  }
  float phi = std::atan2(q.y(), q.x());
  if (phi < 0.f) phi += kTwoPi;
  const AxisVote vp = circular_vote(phi / kTwoPi * c.n_phi - 0.5f, c.n_phi);
  for (int k = 0; k < 4; ++k) {
    if (wrt[k] == 0.f) continue;
    grid[rows[k] + vp.i0] += wrt[k] * vp.w0;
    grid[rows[k] + vp.i1] += wrt[k] * vp.w1;
  }
}

void SphericalVoxelizer::voxelize(const Points& local, float* out, float* scratch) const {
  const VoxelConfig& c = config_;
  const int full = c.n_r * c.n_theta * c.n_phi;
  float* grid = c.msf ? scratch : out;
  if (grid == nullptr) throw std::invalid_argument("SphericalVoxelizer: MSF needs a scratch buffer");
  std::fill(grid, grid + full, 0.f);
  for (const auto& q : local) vote(q, grid);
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
