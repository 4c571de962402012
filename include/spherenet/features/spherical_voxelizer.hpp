// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Spherical voxelization with spherical interpolation (paper eqs. 4-10).
//
// Tensor layout (one patch): float32 [C][N_r][N_theta][N_phi], azimuth fastest.
//   r     = |q| in [0, R]          : N_r bins     (default 15), bin 0 at the centre
//   theta = acos(q_z / r) in [0,pi] : N_theta bins (default 20), bin 0 at the +Z pole (LRF normal)
//   phi   = atan2(q_y, q_x) in [0,2pi): N_phi bins (default 40, 9 degrees each), circular
// A batch for the network is [B][C][N_r][N_theta][N_phi]. Plain grids have C = 1. MSF grids have
// C = 3 and 5 radial bins: channel 0 = bins 0..4, channel 1 = sums of bin pairs (0,1)..(8,9),
// channel 2 = sums of bin triples (0,1,2)..(12,13,14) of the 15-bin grid.
//
// Interpolation: each point votes to the two nearest bin centres ((i + 1/2) * step) along each axis
// with weight 1 - d / step (2 x 2 x 2 = 8 cells). r below the first centre, theta outside the first/last
// centres, and (our fix) r beyond the last centre put the whole weight on the edge bin; phi wraps.
// Points with r > R are dropped; every other point contributes total mass 1. Points whose azimuth is
// undefined (on the z axis, including the keypoint itself) spread their azimuth weight evenly over all
// N_phi bins, which keeps the grid exactly equivariant to rotations about z.
#include <spherenet/types.hpp>

#include <vector>

namespace spherenet {

struct VoxelConfig {
  float radius = 0.30f;  ///< R, must equal the patch radius
  int n_r = 15;
  int n_theta = 20;
  int n_phi = 40;
  bool msf = false;  ///< multiscale fusion (needs n_r divisible by 3): output 3 x (n_r/3) x n_theta x n_phi

  int channels() const { return msf ? 3 : 1; }
  int radial_bins_out() const { return msf ? n_r / 3 : n_r; }
  /// Floats per patch in the output layout.
  int grid_size() const { return channels() * radial_bins_out() * n_theta * n_phi; }
  /// Throws InputError if bins are non-positive, the radius is not positive or MSF does not fit.
  void validate() const;
};

class SphericalVoxelizer {
 public:
  /// How the polar and azimuth angles are computed: Libm = std::acos / std::atan2 (the reference
  /// grids); Polynomial = a branch-free polynomial atan, within 2e-7 rad of them (~1e-6 of a bin) and
  /// several times cheaper, but not the same bits.
  enum class Angles { Libm, Polynomial };
  explicit SphericalVoxelizer(VoxelConfig config = {}, Angles angles = Angles::Libm);
  const VoxelConfig& config() const { return config_; }

  /// Votes `local` points (already in the LRF, keypoint at the origin) into `out`, which must hold
  /// config().grid_size() floats; `out` is overwritten. `scratch` must hold n_r * n_theta * n_phi floats
  /// when MSF is on (unused otherwise), so that batch loops allocate nothing per patch.
  void voxelize(const Points& local, float* out, float* scratch = nullptr) const;

  /// Convenience for tests: returns a freshly allocated grid.
  std::vector<float> voxelize(const Points& local) const;

 private:
  VoxelConfig config_;
  Angles angles_;
};

}  // namespace spherenet
