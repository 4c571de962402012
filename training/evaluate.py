# SPDX-License-Identifier: BSD-3-Clause
"""Validation metrics of a trained model on a shard folder (the same numbers train.py prints).

  /usr/bin/python3 training/evaluate.py --model models/x.pt --shards data/shards_val        # exported file
  /usr/bin/python3 training/evaluate.py --model runs/w8/best.pth --shards data/shards_val   # checkpoint

An exported .pt is fed raw grids exactly as the C++ runtime does (it carries its input normalisation),
so this also checks an export end to end. Prints one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_io  # noqa: E402
import shards as shards_mod  # noqa: E402
import train as tr  # noqa: E402


def main() -> int:
    try:
        return run()
    except model_io.InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def run() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="exported TorchScript .pt or train.py checkpoint .pth")
    ap.add_argument("--shards", required=True)
    ap.add_argument("--samples", type=int, default=4096)
    ap.add_argument("--batch-size", type=int, default=128, help="batch for the loss / d- statistics")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    data = shards_mod.ShardSet(args.shards)
    if args.model.endswith(".pt"):
        meta = model_io.read_meta(args.model)
        model = torch.jit.load(args.model, map_location="cpu")
        for k in ("radius", "n_r", "n_theta", "n_phi", "msf", "points_per_patch"):
            if meta[k] != data.grid[k]:
                print(f"error: model {k}={meta[k]} but shards have {data.grid[k]}", file=sys.stderr)
                return 2
    else:
        model, _ = model_io.load_checkpoint_model(args.model)
    loss_args = argparse.Namespace(mask_radius=0.1, pos_margin=0.1, neg_margin=1.4, symmetric=1)
    ids = data.fixed_sample(args.samples, seed=args.seed)
    print(json.dumps(tr.evaluate(model, data, ids, args.batch_size, loss_args), sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
