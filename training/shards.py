# SPDX-License-Identifier: BSD-3-Clause
"""Memory-mapped patch-pair shards written by build/spherenet_patches (format in apps/spherenet_patches.cpp).

<dir>/index.json                      {"format": 1, "grid": {channels, n_r, n_theta, n_phi, msf, radius,
                                       points_per_patch}, "shards": [{"name", "count"}, ...], ...}
<dir>/<shard>_anchor.npy, _positive.npy  float16 [N, C, R, T, P]  raw vote sums (each grid sums to ~ppp)
<dir>/<shard>_points.npy               float32 [N, 3] anchor positions (per-pair target frame)
<dir>/<shard>_pair.npy                 int32   [N] pair id (samples of one pair are contiguous)

Every array is opened with np.load(mmap_mode='r'): nothing is read until a batch asks for its rows, so a
data set far larger than memory costs only page cache. A batch is gathered shard by shard with sorted row
indices (sequential-ish reads) and converted float16 -> float32 there. Row order inside a batch does not
matter for the hardest-in-batch loss, so batches are returned in that sorted order.

Sample ids are global: shard offsets are the prefix sums of the shard counts in index order.
"""
from __future__ import annotations

import json
import os
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

import grid_layout


class ShardSet:
    """All shards of one export folder; `rows` optionally restricts it to a subset of global sample ids."""

    def __init__(self, folder: str, rows: Optional[np.ndarray] = None):
        self.folder = folder
        path = os.path.join(folder, "index.json")
        if not os.path.isfile(path):
            raise FileNotFoundError(f"{folder}: no index.json (not a spherenet_patches export)")
        with open(path) as f:
            self.index: Dict = json.load(f)
        if self.index.get("format") != 1:
            raise ValueError(f"{path}: unsupported format {self.index.get('format')}")
        self.grid: Dict = self.index["grid"]
        if int(self.grid["channels"]) != self.grid_shape[0]:
            raise ValueError(f"{path}: {self.grid['channels']} channels but msf={self.grid['msf']} "
                             f"grids have {self.grid_shape[0]}")
        self.anchor: List[np.ndarray] = []
        self.positive: List[np.ndarray] = []
        self.points: List[np.ndarray] = []
        self.pair: List[np.ndarray] = []
        counts = []
        for s in self.index["shards"]:
            base = os.path.join(folder, s["name"])
            a = np.load(base + "_anchor.npy", mmap_mode="r")
            p = np.load(base + "_positive.npy", mmap_mode="r")
            pts = np.load(base + "_points.npy", mmap_mode="r")
            pid = np.load(base + "_pair.npy", mmap_mode="r")
            n = int(s["count"])
            if a.shape[0] != n or p.shape != a.shape or pts.shape != (n, 3) or pid.shape != (n,):
                raise ValueError(f"{base}: array shapes {a.shape} {p.shape} {pts.shape} {pid.shape} "
                                 f"do not match count {n}")
            if a.shape[1:] != self.grid_shape:
                raise ValueError(f"{base}: grid {a.shape[1:]} != index.json grid {self.grid_shape}")
            self.anchor.append(a)
            self.positive.append(p)
            self.points.append(pts)
            self.pair.append(pid)
            counts.append(n)
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.total = int(self.offsets[-1])
        self.rows = np.arange(self.total, dtype=np.int64) if rows is None else np.asarray(rows, np.int64)

    # ------------------------------------------------------------------------------------------ info
    @property
    def grid_shape(self) -> Tuple[int, int, int, int]:
        """(C, R, T, P) of one patch, by the MSF rule of grid_layout."""
        return grid_layout.grid_patch_shape(self.grid)

    def __len__(self) -> int:
        return len(self.rows)

    def all_pair_ids(self) -> np.ndarray:
        """Pair id of every global sample (small: 4 bytes a sample)."""
        return np.concatenate([np.asarray(p) for p in self.pair]) if self.pair else np.zeros(0, np.int32)

    def subset(self, rows: np.ndarray) -> "ShardSet":
        """A view on the same memory maps restricted to global sample ids `rows`."""
        other = object.__new__(ShardSet)
        other.__dict__.update(self.__dict__)
        other.rows = np.asarray(rows, np.int64)
        return other

    def split_by_pair(self, val_fraction: float) -> Tuple["ShardSet", "ShardSet"]:
        """(train, val): the last `val_fraction` of pair ids (in export order) are held out, so no pair
        contributes to both. Export order follows the gt lists, i.e. the held-out pairs are the last ones."""
        pid = self.all_pair_ids()[self.rows]
        uniq = np.unique(pid)
        n_val = int(round(len(uniq) * val_fraction))
        if val_fraction > 0 and n_val == 0 and len(uniq) > 1:
            n_val = 1
        val_ids = uniq[len(uniq) - n_val:]
        is_val = np.isin(pid, val_ids)
        return self.subset(self.rows[~is_val]), self.subset(self.rows[is_val])

    # ------------------------------------------------------------------------------------------ data
    def gather(self, ids: np.ndarray) -> Dict[str, np.ndarray]:
        """Samples with global ids `ids` (any order), returned sorted by id: anchor/positive float32
        [B, C, R, T, P], points float32 [B, 3], pair int64 [B]."""
        ids = np.sort(np.asarray(ids, np.int64))
        shard = np.searchsorted(self.offsets, ids, side="right") - 1
        out_a, out_p, out_x, out_i = [], [], [], []
        for s in np.unique(shard):
            local = ids[shard == s] - self.offsets[s]
            # Fancy indexing on a memmap reads just these rows; astype converts float16 -> float32.
            out_a.append(self.anchor[s][local].astype(np.float32))
            out_p.append(self.positive[s][local].astype(np.float32))
            out_x.append(np.asarray(self.points[s][local], np.float32))
            out_i.append(np.asarray(self.pair[s][local], np.int64))
        return {"anchor": np.concatenate(out_a), "positive": np.concatenate(out_p),
                "points": np.concatenate(out_x), "pair": np.concatenate(out_i)}

    def gather_meta(self, ids: np.ndarray) -> Dict[str, np.ndarray]:
        """Only points and pair ids of the samples `ids`, sorted by id as in gather() (what the negative
        mask of a global batch needs; a distributed rank gathers the grids of its own rows only)."""
        ids = np.sort(np.asarray(ids, np.int64))
        shard = np.searchsorted(self.offsets, ids, side="right") - 1
        out_x, out_i = [], []
        for s in np.unique(shard):
            local = ids[shard == s] - self.offsets[s]
            out_x.append(np.asarray(self.points[s][local], np.float32))
            out_i.append(np.asarray(self.pair[s][local], np.int64))
        return {"points": np.concatenate(out_x), "pair": np.concatenate(out_i)}

    def epoch_order(self, seed: int, epoch: int) -> np.ndarray:
        """Global ids of this set in a random order across all shards, a pure function of (seed, epoch)
        so that a resumed run sees exactly the batches it would have seen."""
        rng = np.random.default_rng([seed, epoch, 0x5EED])
        return self.rows[rng.permutation(len(self.rows))]

    def batches(self, seed: int, epoch: int, batch_size: int, start: int = 0):
        """Yields (batch_index, samples) for full batches of one epoch from batch `start` on (the tail
        that does not fill a batch is dropped; it is a different random tail every epoch)."""
        order = self.epoch_order(seed, epoch)
        n_batches = len(order) // batch_size
        for b in range(start, n_batches):
            yield b, self.gather(order[b * batch_size:(b + 1) * batch_size])

    def fixed_sample(self, n: int, seed: int = 0) -> np.ndarray:
        """n global ids drawn once with `seed` (validation subsets), sorted."""
        rng = np.random.default_rng([seed, 0xFA1])
        n = min(n, len(self.rows))
        return np.sort(self.rows[rng.choice(len(self.rows), size=n, replace=False)])


def describe(folder: str) -> str:
    s = ShardSet(folder)
    pid = s.all_pair_ids()
    return (f"{folder}: {s.total} samples in {len(s.anchor)} shards, {len(np.unique(pid))} pairs, "
            f"grid {s.grid_shape}, radius {s.grid['radius']}, points/patch {s.grid['points_per_patch']}")


if __name__ == "__main__":
    import sys
    for d in sys.argv[1:]:
        print(describe(d))
