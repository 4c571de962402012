# SPDX-License-Identifier: BSD-3-Clause
"""What train.py, export_model.py and evaluate.py share: the InputNorm wrapper, the spherenet.json
metadata (built here and nowhere else) and checkpoint loading. Imports only the registry, so both the
trainer and the exporter can import it without importing each other.

Metadata: a flat JSON object stored as the extra file "spherenet.json" of the TorchScript archive.
src/features/scnn_model.cpp (parse_model_info) rejects a file without the REQUIRED_KEYS and checks
them: format == 1; name a string; radius > 0 (metres); n_r, n_theta, n_phi, points_per_patch,
descriptor_dim positive integers; msf a bool, and then n_r divisible by 3. n_r/n_theta/n_phi are the
bins of the plain grid (grid_layout.patch_shape gives the MSF input). Other keys are free-form
(numbers, strings and bools only: the C++ parser reads no nesting).

Checkpoints (torch.save dicts):
  train.py     {"format": 1, "model": registry name, "state_dict": InputNorm state ("net.*" keys),
                "input_norm": {"mode", "scale"}, "grid", "meta", optimizer/scheduler/RNG/position, ...}
  plain        {"format": 1, "model": registry name, "state_dict": bare net, "meta": {overrides}}
"""
from __future__ import annotations

import json
import os
import sys
from typing import Dict, Mapping, Optional, Tuple

import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import grid_layout  # noqa: E402
import spherenet_models as sm  # noqa: E402

METADATA_FILE = "spherenet.json"
METADATA_FORMAT = 1
REQUIRED_KEYS = ("format", "name", "radius", "n_r", "n_theta", "n_phi", "msf", "points_per_patch",
                 "descriptor_dim")
DEFAULT_PATCH = {"radius": 0.3, "points_per_patch": 2048}  # the paper's patch, for models without data
CKPT_FORMAT = 1
INPUT_NORMS = ("log1p", "linear", "none")


class InputError(ValueError):
    """User-fixable input (a file, a flag): the command-line tools print it and exit with status 2."""


# ----------------------------------------------------------------------------------------- model
class InputNorm(nn.Module):
    """Raw vote sums -> log1p(x * scale) (mode "log1p"), x * scale ("linear") or x ("none"), then `net`.

    The C++ runtime feeds raw vote sums, so the normalisation lives inside the exported model; it is
    elementwise, which keeps the net's azimuth-roll invariance."""

    def __init__(self, net: nn.Module, scale: float, mode: str = "log1p"):
        super().__init__()
        if mode not in INPUT_NORMS:
            raise ValueError(f"unknown input normalisation '{mode}'")
        self.net = net
        self.scale = float(scale)
        self.log = mode == "log1p"
        self.mul = mode != "none"
        self.mode = mode

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.mul:
            x = x * self.scale
        if self.log:
            x = torch.log1p(x)
        return self.net(x)

    def describe(self) -> str:
        return f"{self.mode}(x*{self.scale:.6g})"


def input_norm_mode(ts) -> str:
    """The InputNorm mode of a scripted InputNorm (its `log` / `mul` flags)."""
    return "log1p" if ts.log else ("linear" if ts.mul else "none")


def eager_from_state(ts, name: str) -> nn.Module:
    """Registry net `name` (inside InputNorm when the scripted file `ts` has the wrapper) with the file's
    training-form weights, in eval mode."""
    net = sm.build(name)
    state = ts.state_dict()
    if not any(k.startswith("net.") for k in state):
        net.load_state_dict(state)
        return net.eval()
    model = InputNorm(net, float(ts.scale), input_norm_mode(ts))
    model.spec = net.spec
    model.load_state_dict(state)
    return model.eval()


def norm_scale(grid: Mapping) -> float:
    """cells per channel / points per patch: the mean cell value of the whole-sphere channel becomes 1."""
    return grid_layout.cells_per_channel(grid) / float(grid["points_per_patch"])


def build_model(name: str, grid: Mapping, mode: str) -> InputNorm:
    """Registry net `name` inside InputNorm for data of `grid` (index.json); the bins must match."""
    net = sm.build(name)
    s = net.spec
    if bool(s.msf) != bool(grid["msf"]) or (s.n_r, s.n_theta, s.n_phi) != (
            int(grid["n_r"]), int(grid["n_theta"]), int(grid["n_phi"])):
        raise InputError(f"model {name} (msf={s.msf}, bins {s.n_r}x{s.n_theta}x{s.n_phi}) does not "
                         f"match the shards' grid {grid}")
    model = InputNorm(net, norm_scale(grid), mode)
    model.spec = s  # plain attribute (not scripted) so that model_meta works on the wrapper
    return model


# ----------------------------------------------------------------------------------------- metadata
def model_meta(model: nn.Module, grid: Optional[Mapping] = None) -> Dict:
    """The required spherenet.json keys plus cost (and input_norm for a wrapper) of a model with a
    registry spec. grid: the training data's grid (radius, bins, points_per_patch); None: the spec's
    bins with DEFAULT_PATCH."""
    s = model.spec
    if grid is None:
        grid = dict(DEFAULT_PATCH, n_r=s.n_r, n_theta=s.n_theta, n_phi=s.n_phi, msf=s.msf)
    meta = {"format": METADATA_FORMAT, "name": s.name, "radius": float(grid["radius"]),
            "n_r": int(grid["n_r"]), "n_theta": int(grid["n_theta"]), "n_phi": int(grid["n_phi"]),
            "msf": bool(grid["msf"]), "points_per_patch": int(grid["points_per_patch"]),
            "descriptor_dim": int(s.descriptor_dim),
            "flops_per_patch": sm.count_flops(model, s.input_shape(1)), "params": sm.count_params(model)}
    if isinstance(model, InputNorm):
        meta["input_norm"] = model.describe()
    return meta


def input_shape(meta: Mapping, batch: int = 1) -> Tuple[int, ...]:
    """Network input [batch, C, R, T, P] for metadata `meta`."""
    return (batch,) + grid_layout.grid_patch_shape(meta)


def missing_keys(meta: Mapping):
    return [k for k in REQUIRED_KEYS if k not in meta]


def read_meta(path: str) -> Dict:
    extra = {METADATA_FILE: ""}
    torch.jit.load(path, map_location="cpu", _extra_files=extra)
    return json.loads(extra[METADATA_FILE])


# ----------------------------------------------------------------------------------------- checkpoints
def read_checkpoint(path: str):
    try:
        return torch.load(path, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - any unreadable file is the user's input error
        raise InputError(f"cannot read checkpoint {path}: {e}") from e


def is_train_checkpoint(ckpt) -> bool:
    return isinstance(ckpt, dict) and ckpt.get("format") == CKPT_FORMAT and "input_norm" in ckpt


def load_train_checkpoint(path: str) -> Dict:
    ckpt = read_checkpoint(path)
    if not is_train_checkpoint(ckpt):
        raise InputError(f"{path} is not a train.py checkpoint")
    return ckpt


def load_checkpoint_model(path: str) -> Tuple[InputNorm, Dict]:
    """The InputNorm model of a train.py checkpoint (eval mode) and the checkpoint."""
    ckpt = load_train_checkpoint(path)
    model = build_model(ckpt["model"], ckpt["grid"], ckpt["input_norm"]["mode"])
    model.load_state_dict(ckpt["state_dict"])
    return model.eval(), ckpt
