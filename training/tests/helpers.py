# SPDX-License-Identifier: BSD-3-Clause
"""Shared test fixtures: tiny shard sets on disk, small thread counts."""
import json
import os
from typing import Dict, List

import numpy as np
import torch

torch.set_num_threads(1)  # the test machine is shared with C++ builds

PLAIN_GRID = {"channels": 1, "n_r": 15, "n_theta": 20, "n_phi": 40, "msf": False, "radius": 0.3,
              "points_per_patch": 2048}
MSF_GRID = dict(PLAIN_GRID, channels=3, msf=True)


def write_shards(folder: str, counts: List[int], msf: bool = False, seed: int = 0,
                 per_pair: int = 4) -> Dict[str, np.ndarray]:
    """A spherenet_patches export (index.json + float16/float32/int32 .npy per shard) with `counts`
    samples per shard; pair ids run on across shards, `per_pair` consecutive samples per pair.
    The positive is the anchor rolled by 3 azimuth bins plus sparse noise. Returns the concatenated
    arrays as written."""
    os.makedirs(folder, exist_ok=True)
    grid = MSF_GRID if msf else PLAIN_GRID
    shape = (3, 5, 20, 40) if msf else (1, 15, 20, 40)
    rng = np.random.default_rng(seed)
    shards, arrays, first = [], {"anchor": [], "positive": [], "points": [], "pair": []}, 0
    for s, n in enumerate(counts):
        a = ((rng.random((n,) + shape) < 0.05) * rng.integers(1, 20, (n,) + shape)).astype(np.float16)
        p = np.roll(a, 3, axis=-1) + (rng.random(a.shape) < 0.01)  # a few extra votes: d+ > 0
        pts = rng.random((n, 3)).astype(np.float32)
        pid = (first + np.arange(n)) // per_pair
        first += n
        name = f"part{s:02d}"
        for key, arr in (("anchor", a), ("positive", p), ("points", pts), ("pair", pid.astype(np.int32))):
            np.save(os.path.join(folder, f"{name}_{key}.npy"), arr)
            arrays[key].append(arr)
        shards.append({"name": name, "count": n})
    with open(os.path.join(folder, "index.json"), "w") as f:
        json.dump({"format": 1, "grid": grid, "shards": shards}, f)
    return {k: np.concatenate(v) for k, v in arrays.items()}
