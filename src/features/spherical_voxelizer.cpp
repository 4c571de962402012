// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/features/spherical_voxelizer.hpp>

#include "features/patch_kernels.hpp"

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

// libm's angles of a block of points (the reference grids), as the polynomial angles kernel gives them.
void libm_angles(const Point* q, std::size_t n, float* r, float* theta, float* phi, unsigned char* on_axis) {
  for (std::size_t i = 0; i < n; ++i) {
    r[i] = q[i].norm();
    const float rho = std::sqrt(q[i].x() * q[i].x() + q[i].y() * q[i].y());
    // On the z axis the azimuth is undefined (the vote spreads it evenly).
    on_axis[i] = rho <= 1e-7f * std::max(r[i], 1e-12f);
    theta[i] = r[i] > 0.f ? std::acos(std::clamp(q[i].z() / r[i], -1.f, 1.f)) : 0.f;
    phi[i] = 0.f;
    if (!on_axis[i]) {
      phi[i] = std::atan2(q[i].y(), q[i].x());
      if (phi[i] < 0.f) phi[i] += patch_kernels::kTwoPi;
    }
  }
}

}  // namespace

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
  float r[kBlock], theta[kBlock], phi[kBlock];
  unsigned char on_axis[kBlock];
  const patch_kernels::VoteGrid vote_grid{c.radius, c.n_r, c.n_theta, c.n_phi};
  const patch_kernels::Kernels& kernels = patch_kernels::best();
  for (std::size_t first = 0; first < local.size(); first += kBlock) {
    const std::size_t count = std::min(kBlock, local.size() - first);
    if (angles_ == Angles::Polynomial)
      kernels.polynomial_angles(local[first].data(), count, r, theta, phi, on_axis);
    else
      libm_angles(local.data() + first, count, r, theta, phi, on_axis);
    kernels.vote(r, theta, phi, on_axis, count, vote_grid, grid);
  }
  if (!c.msf) return;
  // Multiscale fusion: the same sphere seen with 1-, 2- and 3-bin radial shells (inner third, inner
  // two thirds, whole sphere), so densities and scales mix in one input.
  const int plane = c.n_theta * c.n_phi;
  const int n_out = c.n_r / 3;
  for (int ch = 0; ch < 3; ++ch) {
    const int width = ch + 1;
    for (int i = 0; i < n_out; ++i) {
      float* dst = out + static_cast<std::size_t>(ch * n_out + i) * static_cast<std::size_t>(plane);
      std::fill(dst, dst + plane, 0.f);
      for (int b = 0; b < width; ++b) {
        const float* src = grid + static_cast<std::size_t>(i * width + b) * static_cast<std::size_t>(plane);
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
