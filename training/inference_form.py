# SPDX-License-Identifier: BSD-3-Clause
"""The inference form of a spherical CNN: the same function as SphereNetCNN, built from Conv2d layers only.

Why: on a CPU, oneDNN's Conv3d kernels for these small radial stacks are slow (the first layer has one
input channel), and the Conv3d layers are most of the compact nets' time. A Conv3d whose radial axis is
unpadded is exactly a Conv2d over (theta, phi) whose channels are (radial bin, channel) pairs: output
channel (o, co) reads input channels (o * stride_r + j, ci) for j < kernel_r with the Conv3d weight
[co, ci, j], and every other weight is zero. The zeros add nothing, so the result is the same sum (only
the order of the float additions differs). Dense 2D convolutions in channels-last layout run on the
CPU's bf16 matrix units (AMX) where the 3D ones do not.

Layout: the input [B][C][R][T][P] is reshaped (no copy) to [B][C*R][T][P], channel c * R + r; every later
folded layer writes channel o * C_out + co (radial bin major). Each layer keeps its BatchNorm as a separate
BatchNorm2d whose statistics repeat the 3D one's per radial bin, so torch.jit.freeze folds it into the
convolution with the same per-weight arithmetic as it does for the Conv3d (also in bfloat16, as the C++
runtime runs it). Spherical integrity padding is unchanged: phi wraps by copy, theta pads zeros.
"""
from __future__ import annotations

from typing import List

import torch
import torch.nn as nn
import torch.nn.functional as F

import spherenet_models as sm

FORM = "flat2d-cl"  # metadata value "inference_form" of files written in this form


class FlatConv(nn.Module):
    """Circular phi padding + zero theta padding + Conv2d + BatchNorm2d (or identity) + optional ReLU."""

    def __init__(self, conv: nn.Conv2d, bn: nn.Module, relu: bool, phi_lo: int, phi_hi: int, theta_lo: int,
                 theta_hi: int):
        super().__init__()
        self.conv = conv
        self.bn = bn
        self.relu = nn.ReLU(inplace=True) if relu else nn.Identity()
        self.phi_lo, self.phi_hi, self.theta_lo, self.theta_hi = phi_lo, phi_hi, theta_lo, theta_hi

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = sm.spherical_pad(x, self.phi_lo, self.phi_hi, self.theta_lo, self.theta_hi)
        return self.relu(self.bn(self.conv(x)))


def _repeat_bn(bn: nn.Module, times: int) -> nn.Module:
    """BatchNorm3d/2d over C channels -> BatchNorm2d over times * C (index o * C + c), eval statistics."""
    if isinstance(bn, nn.Identity):
        return nn.Identity()
    out = nn.BatchNorm2d(bn.num_features * times, eps=bn.eps, affine=bn.affine)
    with torch.no_grad():
        out.running_mean.copy_(bn.running_mean.repeat(times))
        out.running_var.copy_(bn.running_var.repeat(times))
        if bn.affine:
            out.weight.copy_(bn.weight.repeat(times))
            out.bias.copy_(bn.bias.repeat(times))
    return out.eval()


def _fold_conv3d(layer: "sm.SphericalConv", depth_in: int, first: bool) -> tuple:
    """One Conv3d SphericalConv over `depth_in` radial bins -> (FlatConv, radial bins out)."""
    c3 = layer.conv
    w3 = c3.weight.detach()
    co, ci, kr = w3.shape[0], w3.shape[1], w3.shape[2]
    sr = c3.stride[0]
    depth_out = (depth_in - kr) // sr + 1
    conv = nn.Conv2d(depth_in * ci, depth_out * co, tuple(w3.shape[3:]), stride=(c3.stride[1], 1),
                     padding=(c3.padding[1], 0), dilation=(c3.dilation[1], c3.dilation[2]),
                     bias=c3.bias is not None)
    with torch.no_grad():
        conv.weight.zero_()
        for o in range(depth_out):
            for j in range(kr):
                d = o * sr + j
                for c in range(ci):
                    src = c * depth_in + d if first else d * ci + c  # the input's channel layout
                    conv.weight[o * co:(o + 1) * co, src] = w3[:, c, j]
        if c3.bias is not None:
            conv.bias.copy_(c3.bias.detach().repeat(depth_out))
    flat = FlatConv(conv, _repeat_bn(layer.bn, depth_out), isinstance(layer.relu, nn.ReLU), layer.phi_lo,
                    layer.phi_hi, layer.theta_lo, layer.theta_hi)
    return flat, depth_out


def _copy_conv2d(layer: "sm.SphericalConv") -> FlatConv:
    bn = layer.bn
    if not isinstance(bn, nn.Identity):
        bn = _repeat_bn(bn, 1)
    c = layer.conv
    conv = nn.Conv2d(c.in_channels, c.out_channels, c.kernel_size, stride=c.stride, padding=c.padding,
                     dilation=c.dilation, bias=c.bias is not None)
    conv.load_state_dict(c.state_dict())
    return FlatConv(conv, bn, isinstance(layer.relu, nn.ReLU), layer.phi_lo, layer.phi_hi, layer.theta_lo,
                    layer.theta_hi)


class FlatSCNN(nn.Module):
    """SphereNetCNN's function with Conv2d layers only, run channels-last (module docstring)."""

    def __init__(self, net: "sm.SphereNetCNN"):
        super().__init__()
        spec = net.spec
        layers: List[nn.Module] = []
        depth = spec.in_radial
        for i, layer in enumerate(net.conv3d):
            flat, depth = _fold_conv3d(layer, depth, first=i == 0)
            layers.append(flat)
        if depth != 1:
            raise ValueError(f"{spec.name}: radial depth after the folded Conv3d layers is {depth}")
        layers += [_copy_conv2d(layer) for layer in net.conv2d]
        self.layers = nn.Sequential(*layers)
        self.in_channels = spec.in_channels * spec.in_radial
        self.spec = spec  # plain attribute (not scripted), for model_meta

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.reshape(x.size(0), self.in_channels, x.size(3), x.size(4))
        x = x.contiguous(memory_format=torch.channels_last)
        x = self.layers(x)
        x = torch.amax(x, dim=(2, 3))
        return F.normalize(x.float(), p=2.0, dim=1)


def to_inference_form(model: nn.Module) -> nn.Module:
    """A copy of `model` (a SphereNetCNN, or an InputNorm wrapping one) with the net in FlatSCNN form,
    in eval mode; other modules are returned unchanged (eval mode)."""
    import model_io  # here: model_io imports the registry, which must not import this module back

    model = model.eval()
    if isinstance(model, sm.SphereNetCNN):
        return FlatSCNN(model).eval()
    if isinstance(model, model_io.InputNorm) and isinstance(model.net, sm.SphereNetCNN):
        wrapped = model_io.InputNorm(FlatSCNN(model.net).eval(), model.scale, model.mode)
        if hasattr(model, "spec"):
            wrapped.spec = model.spec
        return wrapped.eval()
    return model
