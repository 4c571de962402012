# SPDX-License-Identifier: BSD-3-Clause
"""Spherical CNNs for SphereNet descriptors (PyTorch; exported to TorchScript for the C++ runtime).

Input: float32 [B][C][N_r][N_theta][N_phi] (include/spherenet/features/spherical_voxelizer.hpp):
azimuth phi is the LAST axis and circular, elevation theta the one before it, radius before that.
Plain grids: C = 1, N_r = 15; MSF grids: C = 3, N_r = 5 (the rule is grid_layout.patch_shape).
Default 15 x 20 x 40.

Spherical integrity padding, applied before every convolution:
  * phi   : circular (wrap-around copy), so every convolution is equivariant to azimuth shifts;
  * theta : zeros (the poles are not neighbours of each other in this flattening);
  * r     : none, so the radial depth shrinks through the Conv3d layers until it is 1; the tensor is
            then squeezed to 2D over (theta, phi).
Strides are only ever applied along r and theta, never along phi, and the network ends in a global max
pool over (theta, phi): the descriptor is exactly invariant to any whole-bin roll of the input along
phi, for every variant. The output is L2-normalised inside forward().

Registry (`MODELS`, `build(name)`): a training script does `spherenet_models.build("scnn-w8")`.
Costs from count_flops (conv multiply-add = 2 FLOP) and count_params:

  name            input         desc  MFLOP/patch  params   notes
  scnn-paper      1 x 15x20x40   64   5766         2.24 M   the paper's layer list (notes), cost reference
  scnn-paper-msf  3 x  5x20x40   64   3129         1.95 M   our reconstruction of the paper's MSF net
  scnn-w4         1 x 15x20x40   32      5.69     11.2 k    compact, width 4
  scnn-w8         1 x 15x20x40   32     19.9      40.3 k    compact, width 8
  scnn-w12        1 x 15x20x40   32     42.6      87.2 k    compact, width 12
  scnn-w4-msf     3 x  5x20x40   32      5.60     10.9 k
  scnn-w8-msf     3 x  5x20x40   32     17.65     37.9 k
  scnn-w12-msf    3 x  5x20x40   32     36.15     81.0 k

Compact variants (design): the paper's nets spend 3.5 GFLOP in Conv3d layers at full 20 x 40 resolution
with radial depth up to 13. The compact nets (a) collapse the radial axis with radial stride 2
(15 -> 7 -> 3 -> 1, each layer unpadded along r; MSF: 5 -> 3 -> 1), (b) halve theta with stride 2 in the
first two layers (20 -> 10 -> 5; theta has no symmetry to preserve), keeping all 40 azimuth bins, (c)
grow the receptive field in 2D with dilation (2, 4, 8) instead of depth, and (d) use BatchNorm (affine)
+ ReLU after every layer but the last, which is linear (no BN, no ReLU) like the paper's head.

Measured ms/patch (training/bench_models.py, batch 256, 2 threads, AMD EPYC with AVX-512 BF16, torch
1.13; one run on a lightly loaded machine; later runs while other builds loaded the 2 cores were 3-10x
slower and too noisy to use):

  model        fp32   fp32-cl  bf16 autocast  bf16ac-cl  bf16 weights  bf16w-cl
  scnn-w4      0.161  0.217    0.074          0.095      0.070         0.061
  scnn-w8      0.344  0.327    0.117          0.127      0.116         0.113
  scnn-w12     0.642  0.613    0.243          0.226      0.198         0.213
  scnn-w8-msf  0.234  0.380    0.092          0.103      0.096         0.096
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import List, Tuple

import torch
import torch.nn as nn
import torch.nn.functional as F

import grid_layout


# ----------------------------------------------------------------------------------------- layers
def spherical_pad(x: torch.Tensor, phi_lo: int, phi_hi: int, theta_lo: int, theta_hi: int) -> torch.Tensor:
    """Spherical integrity padding of the last two axes (theta, phi): phi wraps around (a copy of the
    other end), theta gets zeros."""
    if phi_lo + phi_hi > 0:
        n_phi = x.size(-1)
        parts: List[torch.Tensor] = []
        if phi_lo > 0:
            parts.append(x.narrow(-1, n_phi - phi_lo, phi_lo))
        parts.append(x)
        if phi_hi > 0:
            parts.append(x.narrow(-1, 0, phi_hi))
        x = torch.cat(parts, dim=-1)
    if theta_lo + theta_hi > 0:
        x = F.pad(x, [0, 0, theta_lo, theta_hi])
    return x


class SphericalConv(nn.Module):
    """Spherical integrity padding + Conv2d (over theta, phi) or Conv3d (over r, theta, phi).

    Padding along an axis totals dilation * (kernel - 1) so that the size is kept (before stride);
    for even totals the theta zeros are left to the convolution itself (cheaper), odd totals are split
    lo = total // 2, hi = total - lo. The phi padding is a wrap-around copy of the other end.
    """

    def __init__(self, dims: int, cin: int, cout: int, kernel: int, dilation: int = 1,
                 stride_r: int = 1, stride_theta: int = 1, kernel_r: int = 3,
                 bn: bool = True, bn_affine: bool = True, relu: bool = True, bias: bool = True):
        super().__init__()
        assert dims in (2, 3)
        total = dilation * (kernel - 1)
        self.phi_lo = total // 2
        self.phi_hi = total - self.phi_lo
        theta_sym = total % 2 == 0
        self.theta_lo = 0 if theta_sym else total // 2
        self.theta_hi = 0 if theta_sym else total - total // 2
        conv_theta_pad = total // 2 if theta_sym else 0
        if dims == 3:
            self.conv = nn.Conv3d(cin, cout, (kernel_r, kernel, kernel), stride=(stride_r, stride_theta, 1),
                                  padding=(0, conv_theta_pad, 0), dilation=(1, dilation, dilation), bias=bias)
            self.bn = nn.BatchNorm3d(cout, affine=bn_affine) if bn else nn.Identity()
        else:
            self.conv = nn.Conv2d(cin, cout, (kernel, kernel), stride=(stride_theta, 1),
                                  padding=(conv_theta_pad, 0), dilation=(dilation, dilation), bias=bias)
            self.bn = nn.BatchNorm2d(cout, affine=bn_affine) if bn else nn.Identity()
        self.relu = nn.ReLU(inplace=True) if relu else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = spherical_pad(x, self.phi_lo, self.phi_hi, self.theta_lo, self.theta_hi)
        return self.relu(self.bn(self.conv(x)))


@dataclass
class L3:
    """Conv3d layer spec: output channels, kernel (theta/phi), radial kernel/stride, theta stride."""
    cout: int
    k: int = 3
    kr: int = 3
    sr: int = 1
    st: int = 1
    bn: bool = True
    relu: bool = True


@dataclass
class L2:
    """Conv2d layer spec: output channels, kernel, dilation, theta stride."""
    cout: int
    k: int = 3
    d: int = 1
    st: int = 1
    bn: bool = True
    relu: bool = True


@dataclass
class ScnnSpec:
    name: str
    msf: bool
    conv3d: List[L3]
    conv2d: List[L2]
    bn_affine: bool = True
    conv_bias: bool = False     # a bias in front of BatchNorm is redundant
    n_r: int = 15               # radial bins of the plain grid (grid_layout.patch_shape gives the MSF input)
    n_theta: int = 20
    n_phi: int = 40
    notes: str = ""

    @property
    def patch_shape(self) -> Tuple[int, int, int, int]:
        return grid_layout.patch_shape(self.n_r, self.n_theta, self.n_phi, self.msf)

    @property
    def in_channels(self) -> int:
        return self.patch_shape[0]

    @property
    def in_radial(self) -> int:
        return self.patch_shape[1]

    @property
    def descriptor_dim(self) -> int:
        return self.conv2d[-1].cout

    def input_shape(self, batch: int = 1) -> Tuple[int, int, int, int, int]:
        return (batch,) + self.patch_shape


class SphereNetCNN(nn.Module):
    """Conv3d stack (radial depth -> 1) -> squeeze -> Conv2d stack -> global max pool -> L2 normalise."""

    def __init__(self, spec: ScnnSpec):
        super().__init__()
        self.spec_name = spec.name
        self.channels_last = False  # set by export/bench: run the 2D part in channels-last layout
        layers3: List[nn.Module] = []
        cin = spec.in_channels
        depth = spec.in_radial
        for l in spec.conv3d:
            layers3.append(SphericalConv(3, cin, l.cout, l.k, 1, l.sr, l.st, l.kr, l.bn, spec.bn_affine,
                                         l.relu, spec.conv_bias or not l.bn))
            depth = (depth - l.kr) // l.sr + 1
            cin = l.cout
        if depth != 1:
            raise ValueError(f"{spec.name}: radial depth after Conv3d layers is {depth}, expected 1")
        layers2: List[nn.Module] = []
        for l in spec.conv2d:
            layers2.append(SphericalConv(2, cin, l.cout, l.k, l.d, 1, l.st, 3, l.bn, spec.bn_affine,
                                         l.relu, spec.conv_bias or not l.bn))
            cin = l.cout
        self.conv3d = nn.Sequential(*layers3)
        self.conv2d = nn.Sequential(*layers2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.conv3d(x).squeeze(2)
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        x = self.conv2d(x)
        x = torch.amax(x, dim=(2, 3))
        return F.normalize(x.float(), p=2.0, dim=1)


# ----------------------------------------------------------------------------------------- registry
# Every registry net is one shape: a Conv3d stack (kernel 3, BN + ReLU) that collapses the radial axis,
# a 3x3 Conv2d body (BN + ReLU) and a dilated 2x2 head without ReLU whose last layer is linear (no BN),
# like the paper's. A spec lists only what differs: per Conv3d layer (channels, radial stride, theta
# stride), per body layer (channels, dilation), per head layer (channels, dilation).
def _assemble(name: str, msf: bool, conv3d, body, head, paper: bool, notes: str) -> ScnnSpec:
    c3 = [L3(c, sr=sr, st=st) for c, sr, st in conv3d]
    c2 = [L2(c, d=d) for c, d in body]
    c2 += [L2(c, k=2, d=d, bn=i + 1 < len(head), relu=False) for i, (c, d) in enumerate(head)]
    # The paper's nets: BN without affine parameters, so the convolutions keep their bias.
    return ScnnSpec(name, msf, c3, c2, bn_affine=not paper, conv_bias=paper, notes=notes)


_PAPER_HEAD = ((64, 4), (64, 8), (64, 16))


def _paper() -> ScnnSpec:
    conv3d = [(c, 1, 1) for c in (8, 16, 32, 64, 64, 128, 128)]  # depth 15 -> 1 over 7 unpadded layers
    body = [(256, 1), (256, 2), (128, 2), (128, 4)]
    return _assemble("scnn-paper", False, conv3d, body, _PAPER_HEAD, True, "paper layer list (no-MSF net)")


def _paper_msf() -> ScnnSpec:
    # The notes give only "Conv3d 3->32->64, then ten 2D layers (64..256) and the same head, ~1.45 GMAC";
    # this channel/dilation list is our reconstruction with that cost.
    conv3d = [(32, 1, 1), (64, 1, 1)]  # depth 5 -> 3 -> 1
    body = [(64, 1), (128, 1), (128, 2), (256, 2), (256, 2), (128, 4), (128, 4), (128, 8), (64, 8), (64, 16)]
    return _assemble("scnn-paper-msf", True, conv3d, body, _PAPER_HEAD, True,
                     "reconstruction of the paper's MSF net")


def _compact_name(msf: bool, w: int) -> str:
    return f"scnn-w{w}-msf" if msf else f"scnn-w{w}"


def _compact(msf: bool, w: int, desc: int = 32) -> ScnnSpec:
    """Compact family; width w scales the channels (w=4: ~6, w=8: ~20, w=12: ~42 MFLOP)."""
    if msf:  # input depth 5: -> 3 -> 1
        conv3d = [(2 * w, 1, 2), (4 * w, 1, 2)]
    else:    # input depth 15: -> 7 -> 3 -> 1
        conv3d = [(w, 2, 2), (2 * w, 2, 2), (4 * w, 1, 1)]
    body = [(4 * w, 2), (4 * w, 4)]  # receptive field grows by dilation, not depth
    return _assemble(_compact_name(msf, w), msf, conv3d, body, [(desc, 8)], False, f"compact width {w}")


_FACTORIES = {"scnn-paper": _paper, "scnn-paper-msf": _paper_msf,
              **{_compact_name(msf, w): functools.partial(_compact, msf, w)
                 for msf in (False, True) for w in (4, 8, 12)}}
MODELS: Tuple[str, ...] = tuple(_FACTORIES)


def spec(name: str) -> ScnnSpec:
    if name not in _FACTORIES:
        raise KeyError(f"unknown model '{name}'; known: {', '.join(MODELS)}")
    return _FACTORIES[name]()


def build(name_or_spec) -> SphereNetCNN:
    s = name_or_spec if isinstance(name_or_spec, ScnnSpec) else spec(name_or_spec)
    model = SphereNetCNN(s)
    model.spec = s  # plain attribute for Python users (not scripted)
    return model


# ----------------------------------------------------------------------------------------- cost
def count_flops(model: nn.Module, input_shape) -> int:
    """Convolution/linear FLOPs of one forward pass over `input_shape` (batch included), counting a
    multiply-add as 2 FLOP: 2 * (C_in / groups) * prod(kernel) * C_out * prod(output spatial) per
    conv. Exact for conv layers (shapes are taken from a real forward); bias, BatchNorm, ReLU,
    padding copies, pooling and normalisation are not counted (they are < 1% for these nets)."""
    total = [0]

    def hook(mod, inp, out):
        if isinstance(mod, (nn.Conv2d, nn.Conv3d)):
            k = 1
            for v in mod.kernel_size:
                k *= v
            total[0] += 2 * (mod.in_channels // mod.groups) * k * out.numel()
        elif isinstance(mod, nn.Linear):
            total[0] += 2 * mod.in_features * out.numel()

    handles = [m.register_forward_hook(hook) for m in model.modules()
               if isinstance(m, (nn.Conv2d, nn.Conv3d, nn.Linear))]
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            param = next(model.parameters(), None)  # on the model's device (a CUDA model in training)
            model(torch.zeros(*input_shape, device=param.device if param is not None else None))
    finally:
        for h in handles:
            h.remove()
        model.train(was_training)
    return total[0]


def count_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


if __name__ == "__main__":
    for n in MODELS:
        m = build(n)
        print(f"{n:16s} desc {m.spec.descriptor_dim:3d}  {count_flops(m, m.spec.input_shape(1)) / 1e6:9.2f} MFLOP"
              f"  {count_params(m) / 1e3:8.1f} k params")
