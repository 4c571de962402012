"""Export a spherical CNN to TorchScript with the metadata the C++ runtime (ScnnModel) needs.

The metadata is a flat JSON object stored as the extra file "spherenet.json" inside the TorchScript
archive (torch.jit.save(..., _extra_files=...)); C++ reads it with torch::jit::load(path, device, extra).
Required keys (the C++ loader rejects a file without them):
  format (1), name (str), radius (float, metres), n_r, n_theta, n_phi (ints: bins of the 15-bin grid;
  an MSF input has n_r / 3 radial bins and 3 channels), msf (bool), points_per_patch (int),
  descriptor_dim (int: the network's output width).
Free-form keys (numbers, strings, bools only; no nesting): flops_per_patch, params, trained_on, ...

Checkpoint format read by the CLI (written by the training script with torch.save):
  {"format": 1, "model": "<registry name, see spherenet_models.MODELS>", "state_dict": {...},
   "meta": {optional metadata overrides, e.g. "radius": 0.3, "trained_on": "3DMatch train"}}

CLI:
  /usr/bin/python3 training/export_model.py --checkpoint ckpt.pth --out models/spherenet_default.pt
  /usr/bin/python3 training/export_model.py --random scnn-w8 --seed 0 --out /tmp/w8.pt   # untrained
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Dict, Optional

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import spherenet_models as sm  # noqa: E402

METADATA_FILE = "spherenet.json"
REQUIRED_KEYS = ("format", "name", "radius", "n_r", "n_theta", "n_phi", "msf", "points_per_patch",
                 "descriptor_dim")


def default_meta(model: torch.nn.Module) -> Dict:
    """Metadata derived from a registry model (its spec), with the paper's patch defaults."""
    s = model.spec
    return {"format": 1, "name": s.name, "radius": 0.3, "n_r": s.n_r, "n_theta": s.n_theta,
            "n_phi": s.n_phi, "msf": s.msf, "points_per_patch": 2048, "descriptor_dim": s.descriptor_dim,
            "flops_per_patch": sm.count_flops(model, s.input_shape(1)), "params": sm.count_params(model)}


def input_shape(meta: Dict, batch: int = 1):
    if meta["msf"]:
        return (batch, 3, meta["n_r"] // 3, meta["n_theta"], meta["n_phi"])
    return (batch, 1, meta["n_r"], meta["n_theta"], meta["n_phi"])


def export(model: torch.nn.Module, meta: Optional[Dict], path: str, validate: bool = True,
           with_metadata: bool = True) -> torch.jit.ScriptModule:
    """Scripts `model` (eval mode) and saves it to `path` with `meta` as spherenet.json.

    `meta` None -> default_meta(model); a dict is merged over default_meta when the model has a spec.
    validate=False / with_metadata=False exist only to make broken fixtures for the C++ tests."""
    model = model.eval()
    full = default_meta(model) if hasattr(model, "spec") else {}
    full.update(meta or {})
    for k, v in full.items():
        if isinstance(v, (dict, list, tuple)) or v is None:
            raise ValueError(f"metadata key '{k}': only numbers, strings and bools are allowed")
    if validate:
        missing = [k for k in REQUIRED_KEYS if k not in full]
        if missing:
            raise ValueError(f"metadata lacks {missing}")
        with torch.no_grad():
            out = model(torch.zeros(*input_shape(full)))
        if out.shape != (1, full["descriptor_dim"]):
            raise ValueError(f"model output {tuple(out.shape)} != (1, {full['descriptor_dim']})")
    scripted = torch.jit.script(model)
    extra = {METADATA_FILE: json.dumps(full, sort_keys=True)} if with_metadata else {}
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    torch.jit.save(scripted, path, _extra_files=extra)
    return scripted


def read_meta(path: str) -> Dict:
    extra = {METADATA_FILE: ""}
    torch.jit.load(path, map_location="cpu", _extra_files=extra)
    return json.loads(extra[METADATA_FILE])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="training checkpoint (format in this file's docstring)")
    src.add_argument("--random", metavar="MODEL", help="export an untrained registry model")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--radius", type=float, help="override the patch radius (metres)")
    ap.add_argument("--points-per-patch", type=int)
    args = ap.parse_args()
    meta: Dict = {}
    if args.checkpoint:
        try:
            ckpt = torch.load(args.checkpoint, map_location="cpu")
        except Exception as e:  # noqa: BLE001 - any unreadable file is the user's input error
            print(f"error: cannot read checkpoint {args.checkpoint}: {e}", file=sys.stderr)
            return 2
        if not isinstance(ckpt, dict) or ckpt.get("format") != 1 or "model" not in ckpt:
            print(f"error: {args.checkpoint} is not a format-1 spherenet checkpoint", file=sys.stderr)
            return 2
        if "input_norm" in ckpt:
            # A train.py checkpoint: its weights sit inside the InputNorm wrapper, which the export must
            # keep (the C++ runtime feeds raw vote sums); train.py owns that path.
            import train  # noqa: E402 (training/ is on sys.path)
            print(json.dumps(train.export_checkpoint(args.checkpoint, args.out), sort_keys=True, default=str))
            return 0
        model = sm.build(ckpt["model"])
        model.load_state_dict(ckpt["state_dict"])
        meta.update(ckpt.get("meta", {}))
    else:
        torch.manual_seed(args.seed)
        model = sm.build(args.random)
        meta["trained_on"] = "untrained (random weights)"
    if args.radius is not None:
        meta["radius"] = args.radius
    if args.points_per_patch is not None:
        meta["points_per_patch"] = args.points_per_patch
    export(model, meta, args.out)
    print(json.dumps(read_meta(args.out), sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
