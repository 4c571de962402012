# SPDX-License-Identifier: BSD-3-Clause
"""Export a spherical CNN to TorchScript with the metadata the C++ runtime (ScnnModel) needs.

The metadata is a flat JSON object stored as the extra file "spherenet.json" inside the TorchScript
archive (torch.jit.save(..., _extra_files=...)); C++ reads it with torch::jit::load(path, device, extra).
Required keys (the C++ loader rejects a file without them; model_io.model_meta builds them):
  format (1), name (str), radius (float, metres), n_r, n_theta, n_phi (ints: bins of the 15-bin grid;
  an MSF input has n_r / 3 radial bins and 3 channels), msf (bool), points_per_patch (int),
  descriptor_dim (int: the network's output width).
Free-form keys (numbers, strings, bools only; no nesting): flops_per_patch, params, trained_on, ...

Checkpoints read by --checkpoint (formats in model_io.py):
  * a train.py checkpoint: exported with its InputNorm wrapper and checked (export_checkpoint);
  * a plain one: {"format": 1, "model": "<registry name, see spherenet_models.MODELS>", "state_dict":
    {...}, "meta": {optional metadata overrides, e.g. "radius": 0.3, "trained_on": "3DMatch train"}}

Every SphereNetCNN also gets its native form (native_form.py: the record spherenet's own fp32 kernels run
without libtorch), checked against the model's output at export.

Registry nets are written in their inference form (inference_form.py: the same function with Conv2d
layers only, channels-last, ~2x faster on CPUs with bf16 matrix units); metadata "inference_form" says so
and "inference_flops_per_patch" counts the folded layers' dense work (flops_per_patch stays the net's own).

CLI:
  /usr/bin/python3 training/export_model.py --checkpoint ckpt.pth --out models/spherenet_default.pt
  /usr/bin/python3 training/export_model.py --random scnn-w8 --seed 0 --out /tmp/w8.pt   # untrained
  /usr/bin/python3 training/export_model.py --from-model old.pt --out new.pt  # re-export a file's weights
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Dict, Optional

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import inference_form  # noqa: E402
import model_io  # noqa: E402
import native_form  # noqa: E402
import spherenet_models as sm  # noqa: E402

# Re-exported: the fixture generator and older scripts use them from here.
METADATA_FILE = model_io.METADATA_FILE
REQUIRED_KEYS = model_io.REQUIRED_KEYS
input_shape = model_io.input_shape
read_meta = model_io.read_meta


def default_meta(model: torch.nn.Module) -> Dict:
    """Metadata derived from a registry model (its spec), with the paper's patch defaults."""
    return model_io.model_meta(model)


def export(model: torch.nn.Module, meta: Optional[Dict], path: str, validate: bool = True,
           with_metadata: bool = True, fast_form: bool = True, native: bool = True) -> torch.jit.ScriptModule:
    """Scripts `model` (eval mode; registry nets in their inference form unless fast_form=False) and saves
    it to `path` with `meta` as spherenet.json.

    `meta` None -> default_meta(model); a dict is merged over default_meta when the model has a spec.
    validate=False / with_metadata=False / native=False exist only to make fixtures for the C++ tests."""
    model = model.eval()
    full = default_meta(model) if hasattr(model, "spec") else {}
    full.update(meta or {})
    written = inference_form.to_inference_form(model) if fast_form else model
    if written is not model:
        full["inference_form"] = inference_form.FORM
        # The net's own input shape: a broken-fixture's metadata may not fit it.
        full["inference_flops_per_patch"] = sm.count_flops(written, model.spec.input_shape(1))
    else:
        full.pop("inference_form", None)
        full.pop("inference_flops_per_patch", None)
    for k, v in full.items():
        if isinstance(v, (dict, list, tuple)) or v is None:
            raise ValueError(f"metadata key '{k}': only numbers, strings and bools are allowed")
    if validate:
        missing = model_io.missing_keys(full)
        if missing:
            raise ValueError(f"metadata lacks {missing}")
        with torch.no_grad():
            out = written(torch.zeros(*input_shape(full)))
        if out.shape != (1, full["descriptor_dim"]):
            raise ValueError(f"model output {tuple(out.shape)} != (1, {full['descriptor_dim']})")
    scripted = torch.jit.script(written)
    extra = {METADATA_FILE: json.dumps(full, sort_keys=True)} if with_metadata else {}
    if native and native_form.has_native_form(model):
        extra[native_form.RECORD] = native_form.checked_blob(model, full if validate else None)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    torch.jit.save(scripted, path, _extra_files=extra)
    return scripted


def checkpoint_export_meta(ckpt: Dict, trained_on: Optional[str] = None) -> Dict:
    """A train.py checkpoint's metadata plus where the run stood (epochs, step, best val top-1)."""
    meta = dict(ckpt["meta"])
    meta.setdefault("epochs", round(ckpt["epoch"] + ckpt["batch_in_epoch"] / ckpt["batches_per_epoch"], 3))
    if "val_top1" not in meta and ckpt["best"].get("val_top1", -1.0) >= 0:
        meta["val_top1"] = ckpt["best"]["val_top1"]  # best so far (this may be last.pth)
    meta["step"] = ckpt["step"]
    if trained_on:
        meta["trained_on"] = trained_on
    return meta


def check_export(model: torch.nn.Module, meta: Dict, path: str) -> None:
    """The file gives the eager model's output and is invariant to an azimuth roll of the input."""
    scripted = torch.jit.load(path, map_location="cpu")
    g = torch.Generator().manual_seed(0)
    x = torch.rand(*input_shape(meta, 4), generator=g) * 2.0
    with torch.no_grad():
        ref, got = model(x), scripted(x)
        rolled = scripted(torch.roll(x, shifts=7, dims=-1))
    if not torch.allclose(ref, got, atol=1e-5) or not torch.allclose(got, rolled, atol=1e-4):
        raise model_io.InputError(f"exported {path} does not reproduce the checkpoint or is not azimuth "
                                  f"invariant (max diff {float((ref - got).abs().max()):.2e} / "
                                  f"{float((got - rolled).abs().max()):.2e})")


def export_checkpoint(path: str, out: str, trained_on: Optional[str] = None) -> Dict:
    """Exports a train.py checkpoint with its InputNorm wrapper (the C++ runtime feeds raw vote sums),
    checks the file and returns its metadata."""
    model, ckpt = model_io.load_checkpoint_model(path)
    meta = checkpoint_export_meta(ckpt, trained_on)
    export(model, meta, out)
    check_export(model, meta, out)
    return read_meta(out)


def model_from_file(path: str):
    """The eager model (InputNorm-wrapped when the file has the wrapper) and metadata of an exported
    registry model in its training form, e.g. to re-export it in the inference form."""
    try:
        meta = read_meta(path)
        ts = torch.jit.load(path, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - an unreadable file is the user's input error
        raise model_io.InputError(f"cannot read model file {path}: {str(e).splitlines()[0]}") from e
    if meta.get("inference_form"):
        raise model_io.InputError(f"{path} is already in inference form {meta['inference_form']}")
    if meta.get("name") not in sm.MODELS:
        raise model_io.InputError(f"{path}: model name {meta.get('name')!r} is not a registry model")
    return model_io.eager_from_state(ts, meta["name"]), meta


def read_any_checkpoint(path: str) -> Dict:
    """A format-1 checkpoint of either kind (formats in the docstring)."""
    ckpt = model_io.read_checkpoint(path)
    if not isinstance(ckpt, dict) or ckpt.get("format") != 1 or "model" not in ckpt:
        raise model_io.InputError(f"{path} is not a format-1 spherenet checkpoint")
    return ckpt


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="training checkpoint (format in this file's docstring)")
    src.add_argument("--random", metavar="MODEL", help="export an untrained registry model")
    src.add_argument("--from-model", metavar="FILE",
                     help="re-export an exported model's weights and metadata (in the inference form)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--radius", type=float, help="override the patch radius (metres)")
    ap.add_argument("--points-per-patch", type=int)
    return ap


def run(args) -> int:
    if args.from_model:
        model, meta = model_from_file(args.from_model)
        export(model, meta, args.out)
        check_export(model, meta, args.out)
        print(json.dumps(read_meta(args.out), sort_keys=True))
        return 0
    if args.checkpoint:
        ckpt = read_any_checkpoint(args.checkpoint)
        if model_io.is_train_checkpoint(ckpt):
            # Its weights sit inside the InputNorm wrapper, which the export must keep; the metadata
            # comes from the training data (--radius / --points-per-patch do not apply).
            print(json.dumps(export_checkpoint(args.checkpoint, args.out), sort_keys=True, default=str))
            return 0
        model = sm.build(ckpt["model"])
        model.load_state_dict(ckpt["state_dict"])
        meta = dict(ckpt.get("meta", {}))
    else:
        torch.manual_seed(args.seed)
        model = sm.build(args.random)
        meta = {"trained_on": "untrained (random weights)"}
    if args.radius is not None:
        meta["radius"] = args.radius
    if args.points_per_patch is not None:
        meta["points_per_patch"] = args.points_per_patch
    export(model, meta, args.out)
    print(json.dumps(read_meta(args.out), sort_keys=True))
    return 0


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(args)
    except model_io.InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
