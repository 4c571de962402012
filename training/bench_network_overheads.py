# SPDX-License-Identifier: BSD-3-Clause
"""Where the inference-form network's CPU time goes besides its convolutions (issue 10, "what would move it").

Times, on random weights and random vote grids (cost does not depend on the values), the bf16 frozen
TorchScript forward of a registry net as the C++ runtime runs it, next to variants that isolate overheads:
  flat       the exported inference form (training/inference_form.py): circular phi padding by copy
             (torch.cat) before every layer
  pad-once   the same function, phi padded once at the input by the sum of all layers' margins, every
             layer then unpadded along phi (wider early layers instead of a copy per layer)
  zero-pad   NOT the same function: the same convolutions with zero phi padding inside the conv, i.e.
             the cost the network would have if the circular copies were free (a custom kernel)
and the input normalisation the model file applies before the net (bf16 cast, scale, log1p), against
the same in float32 followed by one cast. Interleaved rounds, medians, seconds per 5000 patches.

  /usr/bin/python3 training/bench_network_overheads.py --model scnn-w8 --threads 2
"""
from __future__ import annotations

import argparse
import copy
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

import inference_form as inf
import spherenet_models as sm


class _Head(nn.Module):
    """reshape -> channels-last -> layers -> global max -> L2, as FlatSCNN.forward; optional phi pad."""

    def __init__(self, in_channels: int, layers: nn.Module, phi_lo: int = 0, phi_hi: int = 0):
        super().__init__()
        self.in_channels, self.layers, self.phi_lo, self.phi_hi = in_channels, layers, phi_lo, phi_hi

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.reshape(x.size(0), self.in_channels, x.size(3), x.size(4))
        x = sm.spherical_pad(x, self.phi_lo, self.phi_hi, 0, 0)
        x = x.contiguous(memory_format=torch.channels_last)
        x = self.layers(x)
        x = torch.amax(x, dim=(2, 3))
        return F.normalize(x.float(), p=2.0, dim=1)


class _UnpaddedPhi(nn.Module):
    """A FlatConv without its phi padding (theta padding kept)."""

    def __init__(self, layer: inf.FlatConv):
        super().__init__()
        self.conv, self.bn, self.relu = layer.conv, layer.bn, layer.relu
        self.theta_lo, self.theta_hi = layer.theta_lo, layer.theta_hi

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.theta_lo + self.theta_hi > 0:
            x = F.pad(x, [0, 0, self.theta_lo, self.theta_hi])
        return self.relu(self.bn(self.conv(x)))


class _ZeroPhi(nn.Module):
    """A FlatConv whose phi (and theta) padding is zeros inside the convolution: timing only."""

    def __init__(self, layer: inf.FlatConv):
        super().__init__()
        c = layer.conv
        theta = c.padding[0] + max(layer.theta_lo, layer.theta_hi)
        self.conv = nn.Conv2d(c.in_channels, c.out_channels, c.kernel_size, stride=c.stride, dilation=c.dilation,
                              padding=(theta, layer.phi_lo), bias=c.bias is not None)
        self.bn, self.relu = layer.bn, layer.relu

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.relu(self.bn(self.conv(x)))


def _frozen_bf16(m: nn.Module) -> torch.jit.ScriptModule:
    return torch.jit.freeze(torch.jit.script(copy.deepcopy(m).eval().to(torch.bfloat16)))


def _median_seconds(fns: dict, rounds: int, calls: int, per: float) -> dict:
    for f in fns.values():
        f()
    times = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            t = time.perf_counter()
            for _ in range(calls):
                f()
            times[k].append((time.perf_counter() - t) / calls * per)
    return {k: sorted(v)[len(v) // 2] for k, v in times.items()}


def _plain_stack_gflops(batch: int, rounds: int) -> float:
    """What oneDNN reaches here on a conv stack without the net's small shapes and copies (the peak)."""
    layers = [nn.Conv2d(128, 128, 3, padding=1) for _ in range(4)]
    stack = _frozen_bf16(nn.Sequential(*layers).to(memory_format=torch.channels_last))
    x = torch.rand(batch, 128, 20, 40).to(torch.bfloat16).contiguous(memory_format=torch.channels_last)
    flops = 4 * 2 * 128 * 128 * 9 * 20 * 40 * batch
    with torch.inference_mode():
        t = _median_seconds({"stack": lambda: stack(x)}, rounds, 2, 1.0)["stack"]
    return flops / t * 1e-9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="scnn-w8", choices=sorted(sm.MODELS))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=256, help="patches per forward (the C++ default)")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    flat = inf.FlatSCNN(sm.build(args.model).eval()).eval()
    layers = list(flat.layers)
    lo, hi = sum(layer.phi_lo for layer in layers), sum(layer.phi_hi for layer in layers)
    pad_once = _Head(flat.in_channels, nn.Sequential(*[_UnpaddedPhi(layer) for layer in layers]), lo, hi).eval()
    zero_pad = _Head(flat.in_channels, nn.Sequential(*[_ZeroPhi(layer) for layer in layers])).eval()

    spec = flat.spec
    x = torch.rand(args.batch, spec.in_channels, spec.in_radial, 20, 40) * 3.0
    with torch.no_grad():  # pad-once is the same function (fp32 check)
        diff = (flat(torch.log1p(x[:8])) - pad_once(torch.log1p(x[:8]))).abs().max().item()
    print(f"{args.model}, {args.threads} threads, batch {args.batch}; pad-once phi margin {lo}+{hi}, "
          f"max |flat - pad-once| (fp32) {diff:.2e}")
    xb = torch.log1p(x).to(torch.bfloat16)
    nets = {"flat": _frozen_bf16(flat), "pad-once": _frozen_bf16(pad_once), "zero-pad": _frozen_bf16(zero_pad)}
    per = 5000.0 / args.batch
    with torch.inference_mode():
        net_times = _median_seconds({k: (lambda m=m: m(xb)) for k, m in nets.items()}, args.rounds, 4, per)
        scale = 12000.0 / 2048.0
        norm_times = _median_seconds({
            "bf16 cast, scale, log1p (bf16)": lambda: torch.log1p(torch.mul(x.to(torch.bfloat16), scale)),
            "scale, log1p (fp32), bf16 cast": lambda: torch.log1p(torch.mul(x, scale)).to(torch.bfloat16),
            "bf16 cast alone": lambda: x.to(torch.bfloat16),
        }, args.rounds, 4, per)
    flops = sm.count_flops(flat, spec.input_shape(1)) * 5000
    for k, v in net_times.items():
        print(f"  network {k:10s} {v:7.3f} s / 5000 patches ({v / net_times['flat']:.2f}x flat, "
              f"{flops / v * 1e-9:.0f} GFLOP/s of the form's dense work)")
    print(f"  peak: a plain channels-last bf16 stack of 3x3 convs, 128 -> 128 channels on 20 x 40 maps: "
          f"{_plain_stack_gflops(args.batch, args.rounds):.0f} GFLOP/s")
    for k, v in norm_times.items():
        print(f"  input {k:32s} {v:7.3f} s / 5000 patches")


if __name__ == "__main__":
    main()
