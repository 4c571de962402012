# SPDX-License-Identifier: BSD-3-Clause
"""Tensor layout of one spherical voxel grid: the MSF shape rule, written once for all of training/.

A grid is named by the bins of the plain layout (n_r, n_theta, n_phi) and the msf flag, as in
VoxelConfig (include/spherenet/features/spherical_voxelizer.hpp), the shards' index.json and the
exported spherenet.json:
  plain: 1 channel x n_r radial bins                  (default 1 x 15 x 20 x 40)
  MSF  : 3 channels (scales) x n_r / 3 radial bins    (default 3 x  5 x 20 x 40)
Kept free of torch so that the numpy-only shard reader can use it.
"""
from __future__ import annotations

from typing import Mapping, Tuple

MSF_SCALES = 3  # multiscale fusion stacks three radial scales as channels


def patch_shape(n_r: int, n_theta: int, n_phi: int, msf: bool) -> Tuple[int, int, int, int]:
    """(channels, radial bins, theta bins, phi bins) of one patch: VoxelConfig::channels() and
    radial_bins_out() of the C++ side."""
    if msf:
        return (MSF_SCALES, n_r // MSF_SCALES, n_theta, n_phi)
    return (1, n_r, n_theta, n_phi)


def grid_patch_shape(grid: Mapping) -> Tuple[int, int, int, int]:
    """patch_shape of a dict with n_r, n_theta, n_phi, msf (index.json grid, spherenet.json, spec)."""
    return patch_shape(int(grid["n_r"]), int(grid["n_theta"]), int(grid["n_phi"]), bool(grid["msf"]))


def cells_per_channel(grid: Mapping) -> int:
    """Cells of one channel (radial x theta x phi): the input normalisation divides by the points."""
    _, n_r, n_theta, n_phi = grid_patch_shape(grid)
    return n_r * n_theta * n_phi
