# SPDX-License-Identifier: BSD-3-Clause
"""The native form of a spherical CNN: its layers and weights as one flat binary record, which the C++
runtime (src/features/native_network.*) runs with its own AVX2/FMA kernels, without libtorch.

Why: on CPUs without bf16 matrix units, libtorch spends most of this small net's time outside the
arithmetic (padding copies, narrow layers, the inference form's folded zeros), and loading libtorch costs
~0.8 s per process. The native runtime computes the training form's convolutions (no folded zeros) with
the BatchNorm folded into each convolution's weights and bias.

The record is the extra file "spherenet_native.bin" of the TorchScript archive, little-endian:
  header   8 bytes "SPHNATV1", then int32: version (1), layer count, input channels, radial bins, theta
           bins, phi bins, input normalisation (0 none, 1 x * scale, 2 log1p(x * scale)); float32 scale
  layer    16 int32: cin, cout, kernel r / theta / phi, stride r / theta, dilation theta / phi,
           theta zero padding lo / hi, phi circular padding lo / hi, relu (0/1), 0, 0;
           then float32 weights [cout][kr][ktheta][kphi][cin] and bias [cout]
After the last layer: global max over all cells, L2 normalisation (as SphereNetCNN.forward).

CLI (adds the record to a model file, checking the native form against the file's own output):
  /usr/bin/python3 training/native_form.py models/spherenet_default.pt [--out other.pt]
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import sys
from typing import List

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_io  # noqa: E402
import spherenet_models as sm  # noqa: E402

RECORD = "spherenet_native.bin"
MAGIC = b"SPHNATV1"
NORM_CODES = {"none": 0, "linear": 1, "log1p": 2}


def _folded(layer: "sm.SphericalConv"):
    """(weights [cout][kr][kt][kp][cin], bias [cout]) of a SphericalConv with its eval BatchNorm folded."""
    w = layer.conv.weight.detach().double()
    if w.dim() == 4:
        w = w.unsqueeze(2)  # Conv2d: radial kernel 1
    cout = w.shape[0]
    b = layer.conv.bias.detach().double() if layer.conv.bias is not None else torch.zeros(cout, dtype=torch.double)
    bn = layer.bn
    if not isinstance(bn, nn.Identity):
        s = 1.0 / torch.sqrt(bn.running_var.double() + bn.eps)
        if bn.affine:
            s = s * bn.weight.detach().double()
        shift = bn.bias.detach().double() if bn.affine else torch.zeros(cout, dtype=torch.double)
        b = (b - bn.running_mean.double()) * s + shift
        w = w * s.view(-1, 1, 1, 1, 1)
    return w.permute(0, 2, 3, 4, 1).contiguous().float(), b.float()


def _layer_header(layer: "sm.SphericalConv") -> List[int]:
    c = layer.conv
    three = isinstance(c, nn.Conv3d)
    kr, kt, kp = c.kernel_size if three else (1,) + tuple(c.kernel_size)
    sr, st = (c.stride[0], c.stride[1]) if three else (1, c.stride[0])
    dt, dp = (c.dilation[1], c.dilation[2]) if three else tuple(c.dilation)
    pad_t = c.padding[1] if three else c.padding[0]
    if (c.padding[2] if three else c.padding[1]) != 0 or (three and c.padding[0] != 0) or c.groups != 1:
        raise ValueError("native form: only theta padding inside the convolution, no groups")
    relu = isinstance(layer.relu, nn.ReLU)
    return [c.in_channels, c.out_channels, kr, kt, kp, sr, st, dt, dp, layer.theta_lo + pad_t,
            layer.theta_hi + pad_t, layer.phi_lo, layer.phi_hi, int(relu), 0, 0]


def native_blob(model: nn.Module) -> bytes:
    """The record of an eager registry model (a SphereNetCNN, or an InputNorm wrapping one)."""
    net, mode, scale = model, "none", 1.0
    if isinstance(model, model_io.InputNorm):
        net, mode, scale = model.net, model.mode, float(model.scale)
    if not isinstance(net, sm.SphereNetCNN):
        raise ValueError("native form: not a SphereNetCNN")
    c, r, t, p = net.spec.patch_shape
    layers = list(net.conv3d) + list(net.conv2d)
    out = bytearray(MAGIC)
    out += struct.pack("<7if", 1, len(layers), c, r, t, p, NORM_CODES[mode], scale)
    for layer in layers:
        w, b = _folded(layer)
        out += struct.pack("<16i", *_layer_header(layer))
        out += w.numpy().astype("<f4").tobytes() + b.numpy().astype("<f4").tobytes()
    return bytes(out)


def has_native_form(model: nn.Module) -> bool:
    net = model.net if isinstance(model, model_io.InputNorm) else model
    return isinstance(net, sm.SphereNetCNN)


def checked_blob(model: nn.Module, meta) -> bytes:
    """native_blob(model), checked against the model on random sparse grids when `meta` is given."""
    blob = native_blob(model)
    if meta is not None:
        g = torch.Generator().manual_seed(0)
        x = torch.rand(*model_io.input_shape(meta, 4), generator=g) * 3.0
        x[x < 1.5] = 0.0
        with torch.no_grad():
            diff = float((reference_forward(blob, x) - model.eval()(x)).abs().max())
        if diff > 1e-4:
            raise ValueError(f"the native form differs from the model by {diff:.2e}")
    return blob


def eager_from_inference_form(ts: torch.jit.ScriptModule, meta: dict) -> nn.Module:
    """The training-form model (InputNorm + SphereNetCNN) of a file written in the flat2d-cl inference form:
    each folded Conv3d's kernel is read back from its first radial output block (inference_form._fold_conv3d
    writes output (o, co) from input (o * stride_r + j, ci); o = 0 holds every tap)."""
    net = sm.build(meta["name"]).eval()
    flat = list(ts.net.layers.children()) if hasattr(ts, "net") else list(ts.layers.children())
    ours = list(net.conv3d) + list(net.conv2d)
    depth = net.spec.in_radial
    with torch.no_grad():
        for i, (layer, f) in enumerate(zip(ours, flat)):
            wf = f.conv.weight
            if isinstance(layer.conv, nn.Conv3d):
                co, ci, kr = layer.conv.weight.shape[:3]
                for j in range(kr):
                    for ch in range(ci):
                        src = ch * depth + j if i == 0 else j * ci + ch
                        layer.conv.weight[:, ch, j] = wf[:co, src]
                depth = (depth - kr) // layer.conv.stride[0] + 1
            else:
                co = layer.conv.weight.shape[0]
                layer.conv.weight.copy_(wf)
            if layer.conv.bias is not None:
                layer.conv.bias.copy_(f.conv.bias[:co])
            if not isinstance(layer.bn, nn.Identity):
                for name in ("running_mean", "running_var", "weight", "bias"):
                    getattr(layer.bn, name).copy_(getattr(f.bn, name)[:co])
    if not hasattr(ts, "net"):
        return net
    return model_io.InputNorm(net, float(ts.scale), model_io.input_norm_mode(ts)).eval()


def reference_forward(blob: bytes, x: torch.Tensor) -> torch.Tensor:
    """The record's function in torch (the semantics the C++ runtime implements), for checks."""
    c, r, t, p = struct.unpack_from("<4i", blob, 16)
    n_layers, norm = struct.unpack_from("<i", blob, 12)[0], struct.unpack_from("<i", blob, 32)[0]
    scale = struct.unpack_from("<f", blob, 36)[0]
    x = x.reshape(x.shape[0], c, r, t, p).float()
    if norm >= 1:
        x = x * scale
    if norm == 2:
        x = torch.log1p(x)
    off = 40
    for _ in range(n_layers):
        h = struct.unpack_from("<16i", blob, off)
        off += 64
        cin, cout, kr, kt, kp, sr, st, dt, dp, tlo, thi, plo, phi, relu = h[:14]
        n = cout * kr * kt * kp * cin
        w = torch.frombuffer(bytearray(blob[off:off + 4 * n]), dtype=torch.float32).view(cout, kr, kt, kp, cin)
        off += 4 * n
        b = torch.frombuffer(bytearray(blob[off:off + 4 * cout]), dtype=torch.float32)
        off += 4 * cout
        x = torch.cat([x[..., x.shape[-1] - plo:], x, x[..., :phi]], dim=-1) if plo + phi else x
        x = F.pad(x, [0, 0, tlo, thi])
        x = F.conv3d(x, w.permute(0, 4, 1, 2, 3), b, stride=(sr, st, 1), dilation=(1, dt, dp))
        if relu:
            x = torch.relu(x)
    return F.normalize(torch.amax(x, dim=(2, 3, 4)), p=2.0, dim=1)


def add_record(path: str, out: str) -> float:
    """Writes `path` with the native record to `out`; returns the largest difference of the record's
    function from the file's own output on random grids (raises when above 1e-4)."""
    extra = {model_io.METADATA_FILE: ""}
    ts = torch.jit.load(path, map_location="cpu", _extra_files=extra)
    meta = json.loads(extra[model_io.METADATA_FILE])
    if meta.get("name") not in sm.MODELS:
        raise model_io.InputError(f"{path}: model name {meta.get('name')!r} is not a registry model")
    eager = eager_from_inference_form(ts, meta) if meta.get("inference_form") else model_io.eager_from_state(ts, meta["name"])
    blob = native_blob(eager)
    g = torch.Generator().manual_seed(0)
    x = torch.rand(*model_io.input_shape(meta, 8), generator=g) * 3.0
    x[x < 1.5] = 0.0  # most cells of a real grid are empty
    with torch.no_grad():
        diff = float((reference_forward(blob, x) - ts(x)).abs().max())
    if diff > 1e-4:
        raise model_io.InputError(f"{path}: the native form differs from the file by {diff:.2e}")
    torch.jit.save(ts, out, _extra_files={model_io.METADATA_FILE: extra[model_io.METADATA_FILE], RECORD: blob})
    return diff


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", help="exported model file (TorchScript archive with spherenet.json)")
    ap.add_argument("--out", help="output file (default: rewrite the model file)")
    args = ap.parse_args(argv)
    try:
        diff = add_record(args.model, args.out or args.model)
    except model_io.InputError as e:
        print(f"native_form: {e}", file=sys.stderr)
        return 2
    print(f"{args.out or args.model}: native record added (max difference from the file {diff:.2e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
