# SPDX-License-Identifier: BSD-3-Clause
"""Train a SphereNet spherical CNN on patch-pair shards (build/spherenet_patches), CPU, with resume.

  /usr/bin/python3 training/train.py --train SHARDS --val VAL_SHARDS --model scnn-w8 --out runs/w8 \
      --epochs 30 --time-budget 50
  /usr/bin/python3 training/train.py --resume runs/w8/last.pth --time-budget 50      # continues exactly
  /usr/bin/python3 training/train.py --export runs/w8/best.pth --to models/spherenet_default.pt
  /usr/bin/python3 training/train.py --smoke --train SHARDS                          # 2 steps + export
  /usr/bin/python3 -m torch.distributed.run --nproc_per_node 2 training/train.py ...  # data parallel (below)

Model: the registry net (spherenet_models.build) inside model_io.InputNorm, which maps the raw vote sums
the C++ runtime feeds (each grid sums to points_per_patch) to log1p(x * cells / points_per_patch): mean
cell value 1 before the log, and the log tames the dense cells near the surface. It is elementwise, so the
azimuth-roll invariance of the net is kept. The exported TorchScript file is that wrapper.

Loss (SPHERENET_NOTES.md "Loss and training"): descriptors are L2-normalised by the net; d+_i = |a_i - p_i|;
d-_i = min_{j != i} |a_i - p_j| (hardest in batch); with --symmetric (default) also the hardest anchor for
every positive, min_{j != i} |a_j - p_i|, averaged with the first. Negatives j of the same pair whose anchor
lies within --mask-radius of anchor i are masked (a safety net: the export spaces anchors >= 10 cm apart).
L = mean(relu(d+ - 0.1)) + mean(relu(1.4 - d-)). Anchor and positive go through one forward pass (2B
patches) so BatchNorm sees both. Augmentation: an independent random whole-bin roll along azimuth for
every anchor and every positive (the LRF's azimuth is arbitrary at test time too).

Data order and augmentation are pure functions of (seed, epoch, step), so --resume needs only the
position; the checkpoint also carries model, optimizer, scheduler and RNG states, the arguments and the
running sums of the epoch's training loss (so that a resumed epoch logs the same mean).

Data parallel (torchrun, distributed.py): W processes, on one machine or several (--nnodes), each take B/W
rows of every global batch of --batch-size B; BatchNorm statistics and the loss are over the global batch,
DDP averages the gradients, so a run equals the single-process run at the same B and seed up to the order
of floating-point sums (tests/test_distributed.py states the tolerance). Only rank 0 prints, logs,
validates and writes checkpoints; --resume works with any W that divides B.

Checkpoint (torch.save dict): {"format": 1, "model": registry name, "state_dict": InputNorm state
(keys "net.*"), "input_norm": {...}, "meta": {export metadata}, "grid", "optimizer", "scheduler", "epoch",
"batch_in_epoch", "batches_per_epoch", "step", "rng", "args", "best", "history", "epoch_train_loss",
"world_size"}.
Both --export here and export_model.py --checkpoint export it (export_model.export_checkpoint).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import random
import sys
import tempfile
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from torch.nn.parallel import DistributedDataParallel

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import distributed  # noqa: E402
import model_io  # noqa: E402
import shards as shards_mod  # noqa: E402
import spherenet_models as sm  # noqa: E402
# The shared model/checkpoint pieces, under the names this module has always offered.
from export_model import export_checkpoint  # noqa: E402,F401
from model_io import (CKPT_FORMAT, InputError, InputNorm, build_model, load_checkpoint_model,  # noqa: E402,F401
                      norm_scale)

load_checkpoint = model_io.load_train_checkpoint


def fail(msg: str):
    """User-fixable input error: main() prints it on stderr and exits with status 2."""
    raise InputError(msg)


# ----------------------------------------------------------------------------------------- loss
def pair_distances(a: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    """|a_i - p_j| for unit rows: sqrt(2 - 2 a.p), clamped away from 0 for a finite gradient."""
    return torch.sqrt(torch.clamp(2.0 - 2.0 * (a @ p.t()), min=1e-8))


def negative_mask(points: torch.Tensor, pair: torch.Tensor, radius: float) -> torch.Tensor:
    """True where j is not a valid negative for i: j == i, or same pair and anchors within `radius`."""
    same = pair[:, None] == pair[None, :]
    close = torch.cdist(points, points) < radius
    return (same & close) | torch.eye(len(pair), dtype=torch.bool)


def contrastive_loss(a: torch.Tensor, p: torch.Tensor, mask: torch.Tensor, pos_margin: float = 0.1,
                     neg_margin: float = 1.4, symmetric: bool = True, all_negatives: bool = False):
    """Hardest-in-batch margin loss; returns (loss, mean d+, mean hardest d-).

    all_negatives: the negative term averages relu(neg_margin - d_ij) over every valid j instead of
    taking the hardest one (warm-up: from a collapsed start every negative pushes, not just one)."""
    d = pair_distances(a, p)
    d_pos = torch.diagonal(d)
    big = d.masked_fill(mask, 10.0)              # distances are <= 2, so 10 never wins a min
    d_neg = big.min(dim=1).values                # hardest positive for every anchor
    if all_negatives:
        valid = (~mask).float()
        neg_all = (F.relu(neg_margin - d) * valid).sum() / valid.sum().clamp(min=1.0)
        return F.relu(d_pos - pos_margin).mean() + neg_all, d_pos.mean().detach(), d_neg.mean().detach()
    neg_term = F.relu(neg_margin - d_neg)
    if symmetric:
        d_neg_p = big.min(dim=0).values          # hardest anchor for every positive
        neg_term = 0.5 * (neg_term + F.relu(neg_margin - d_neg_p))
    loss = F.relu(d_pos - pos_margin).mean() + neg_term.mean()
    return loss, d_pos.mean().detach(), d_neg.mean().detach()


# ----------------------------------------------------------------------------------------- data
def roll_azimuth(x: torch.Tensor, shifts: torch.Tensor) -> torch.Tensor:
    """Per-sample torch.roll along the last axis: out[b, ..., k] = x[b, ..., (k - shift_b) mod P]."""
    n_phi = x.size(-1)
    idx = (torch.arange(n_phi)[None, :] - shifts[:, None]) % n_phi
    idx = idx.view(x.size(0), *([1] * (x.dim() - 2)), n_phi).expand_as(x)
    return torch.gather(x, x.dim() - 1, idx)


def to_tensors(batch: Dict[str, np.ndarray], augment_rng: Optional[np.random.Generator], lo: int = 0,
               total: Optional[int] = None):
    """Tensors of a batch, rolled by draws of `augment_rng`. A distributed rank holds rows [lo, lo + len)
    of a global batch of `total` rows: the draws are made for the global batch (anchors, then positives)
    and sliced, so every row gets the roll it gets in a single process."""
    a = torch.from_numpy(batch["anchor"])
    p = torch.from_numpy(batch["positive"])
    if augment_rng is not None:
        n_phi, n = a.size(-1), len(a) if total is None else total
        a = roll_azimuth(a, torch.from_numpy(augment_rng.integers(0, n_phi, n)[lo:lo + len(a)]))
        p = roll_azimuth(p, torch.from_numpy(augment_rng.integers(0, n_phi, n)[lo:lo + len(p)]))
    return a, p, torch.from_numpy(batch["points"]), torch.from_numpy(batch["pair"])


def step_rng(seed: int, step: int) -> np.random.Generator:
    return np.random.default_rng([seed, step, 0xA06])


# ----------------------------------------------------------------------------------------- eval
@torch.no_grad()
def descriptors(model: nn.Module, data: shards_mod.ShardSet, ids: np.ndarray, chunk: int = 512,
                device: Optional[torch.device] = None):
    """Descriptors of anchors and positives (on the CPU), anchor points and pair ids of samples `ids`."""
    model.eval()
    out_a, out_p, pts, pid = [], [], [], []
    for s in range(0, len(ids), chunk):
        b = data.gather(ids[s:s + chunk])
        a, p, x, i = to_tensors(b, None)
        batch = torch.cat([a, p])
        d = model(batch if device is None else batch.to(device)).float().cpu()
        out_a.append(d[:len(a)])
        out_p.append(d[len(a):])
        pts.append(x)
        pid.append(i)
    return torch.cat(out_a), torch.cat(out_p), torch.cat(pts), torch.cat(pid)


def top1(a: torch.Tensor, p: torch.Tensor, m: int, seed: int = 0) -> float:
    """Share of anchors whose nearest positive (in a random group of m pairs) is their own; averaged over
    the disjoint groups of a fixed random permutation (the incomplete last group is dropped)."""
    n = (len(a) // m) * m
    if n == 0:
        return float("nan")
    perm = torch.from_numpy(np.random.default_rng([seed, m]).permutation(len(a))[:n])
    hits = 0
    for g in perm.view(-1, m):
        d = pair_distances(a[g], p[g])
        hits += int((d.argmin(dim=1) == torch.arange(m)).sum())
    return hits / n


def top1_within_pair(a: torch.Tensor, p: torch.Tensor, pid: torch.Tensor) -> float:
    """Top-1 among the samples of the same fragment pair only (what registration has to match)."""
    hits, n = 0, 0
    for u in torch.unique(pid):
        g = (pid == u).nonzero().flatten()
        if len(g) < 2:
            continue
        d = pair_distances(a[g], p[g])
        hits += int((d.argmin(dim=1) == torch.arange(len(g))).sum())
        n += len(g)
    return hits / max(n, 1)


def evaluate(model: nn.Module, val: shards_mod.ShardSet, ids: np.ndarray, batch: int, args,
             device: Optional[torch.device] = None) -> Dict:
    t0 = time.time()
    a, p, x, pid = descriptors(model, val, ids, device=device)
    losses, dps, dns = [], [], []
    n = (len(a) // batch) * batch
    perm = torch.from_numpy(np.random.default_rng([7, batch]).permutation(len(a))[:n])
    for g in perm.view(-1, batch) if n else []:
        l, dp, dn = contrastive_loss(a[g], p[g], negative_mask(x[g], pid[g], args.mask_radius),
                                     args.pos_margin, args.neg_margin, args.symmetric)
        losses.append(float(l)); dps.append(float(dp)); dns.append(float(dn))
    return {"val_loss": float(np.mean(losses)) if losses else float("nan"),
            "val_dpos": float(np.mean(dps)) if dps else float("nan"),
            "val_dneg": float(np.mean(dns)) if dns else float("nan"),
            "val_top1_256": top1(a, p, 256), "val_top1_1024": top1(a, p, 1024),
            "val_top1_pair": top1_within_pair(a, p, pid), "val_n": len(a), "val_s": time.time() - t0}


def primary_top1(v: Dict) -> float:
    t = v.get("val_top1_1024", float("nan"))
    return v.get("val_top1_256", float("nan")) if math.isnan(t) else t


# ----------------------------------------------------------------------------------------- checkpoint
def export_meta(model: InputNorm, grid: Dict, trained_on: str) -> Dict:
    return dict(model_io.model_meta(model, grid), trained_on=trained_on)


def save_checkpoint(path: str, state: Dict) -> None:
    tmp = path + ".tmp"
    torch.save(state, tmp)
    os.replace(tmp, path)  # atomic: a crash mid-write never leaves a broken last.pth


def rng_states() -> Dict:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_rng_states(r: Dict) -> None:
    torch.set_rng_state(r["torch"])
    np.random.set_state(r["numpy"])
    random.setstate(r["python"])


def fmt_time(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


# ----------------------------------------------------------------------------------------- setup
RESUME_OVERRIDES = ("epochs", "time_budget", "ckpt_minutes", "log_every", "val_every", "max_steps", "out")
SESSION_ONLY = ("time_budget", "max_steps")
DEFAULTS = {"epochs": 30, "time_budget": 0.0, "ckpt_minutes": 10.0, "log_every": 20, "val_every": 0,
            "max_steps": 0, "out": None}


def session_args(args) -> Tuple[argparse.Namespace, Optional[Dict]]:
    """(arguments of this session, checkpoint to resume or None). A resumed run keeps its saved
    arguments except the RESUME_OVERRIDES given now; the limits of one session are not inherited."""
    ckpt = None
    if args.resume:
        ckpt = load_checkpoint(args.resume)
        saved = vars(parser().parse_args([]))  # options added since the checkpoint get their defaults
        saved.update(ckpt["args"])
        for k in RESUME_OVERRIDES:  # everything else continues as it was
            if getattr(args, k) is not None:
                saved[k] = getattr(args, k)
            elif k in SESSION_ONLY:
                saved[k] = None
        saved["resume"] = args.resume
        saved["threads"] = args.threads
        saved["device"] = args.device
        args = argparse.Namespace(**saved)
    for k, v in DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if not args.out:
        fail("--out DIR is required")
    return args, ckpt


def open_shards(folder: str) -> shards_mod.ShardSet:
    try:
        return shards_mod.ShardSet(folder)
    except (OSError, ValueError, KeyError) as e:
        fail(f"cannot read shards {folder}: {e}")


def load_data(args):
    train = open_shards(args.train)
    if args.val:
        val = open_shards(args.val)
        if val.grid != train.grid:
            fail(f"--val grid {val.grid} != --train grid {train.grid}")
    else:
        train, val = train.split_by_pair(args.val_fraction)
    return train, val


@dataclass
class Window:
    """Training statistics between two progress lines; t0 excludes validation/checkpoint pauses."""
    t0: float = field(default_factory=time.time)
    loss: float = 0.0
    dpos: float = 0.0
    dneg: float = 0.0
    n: int = 0
    data_s: float = 0.0

    def add(self, loss: float, dpos: float, dneg: float) -> None:
        self.loss += loss
        self.dpos += dpos
        self.dneg += dneg
        self.n += 1


@dataclass
class EpochLoss:
    """Running sum of the training loss over the current epoch (checkpointed, so that a resumed epoch
    reports the same mean as an uninterrupted one)."""
    sum: float = 0.0
    steps: int = 0

    def mean(self) -> float:
        return self.sum / max(self.steps, 1)


# ----------------------------------------------------------------------------------------- training
class TrainingRun:
    """One session of a run: data, model, optimiser and position (epoch, batch, step), set up fresh from
    the arguments or restored from the checkpoint, then trained by run()."""

    def __init__(self, args, ckpt: Optional[Dict], ctx: Optional[distributed.Context] = None):
        self.args = args
        self.ctx = ctx or distributed.Context()
        os.makedirs(args.out, exist_ok=True)
        self.train_set, self.val_set = load_data(args)
        self.grid = self.train_set.grid
        if len(self.train_set) < args.batch_size:
            fail(f"{len(self.train_set)} training samples < batch size {args.batch_size}")
        if args.batch_size % self.ctx.world:
            fail(f"batch size {args.batch_size} is not a multiple of the {self.ctx.world} processes")
        self.build_model_and_optimizer()
        self.epoch, self.start_batch, self.step = 0, 0, 0
        self.best: Dict = {"val_top1": -1.0}
        self.history: List[Dict] = []
        self.epoch_loss = EpochLoss()
        self.resumed = ckpt is not None
        if ckpt is not None:
            self.restore(ckpt)
        self.val_ids = self.val_set.fixed_sample(args.val_samples, seed=args.seed)
        self.trained_on = args.trained_on or f"{os.path.abspath(args.train)} ({len(self.train_set)} samples)"
        self.log_path = os.path.join(args.out, "log.jsonl")
        self.print_setup()
        self.t_start = time.time()
        self.last_ckpt = self.t_start

    def build_model_and_optimizer(self) -> None:
        args = self.args
        # Seeds first: the weight initialisation is the first user of the torch RNG.
        torch.manual_seed(args.seed)
        np.random.seed(args.seed)
        random.seed(args.seed)
        self.model = build_model(args.model, self.grid, args.input_norm).to(self.ctx.device)
        self.model.net.channels_last = args.channels_last
        self.forward_model: nn.Module = self.model
        if self.ctx.distributed:
            # BatchNorm over the global batch, then DDP (its gradient all-reduce averages over the ranks).
            distributed.convert_global_bn(self.model)
            self.forward_model = DistributedDataParallel(
                self.model, device_ids=[self.ctx.device.index] if self.ctx.device.type == "cuda" else None,
                broadcast_buffers=False)  # the running statistics are global already, equal on every rank
        self.opt = torch.optim.Adam(self.model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
        self.per_epoch = len(self.train_set) // args.batch_size
        by_epochs = max(1, args.lr_step_epochs * self.per_epoch)
        self.lr_step = args.lr_step_steps if args.lr_step_steps > 0 else by_epochs
        self.sched = torch.optim.lr_scheduler.StepLR(self.opt, step_size=self.lr_step, gamma=args.lr_gamma)

    def restore(self, ckpt: Dict) -> None:
        self.model.load_state_dict(ckpt["state_dict"])
        self.opt.load_state_dict(ckpt["optimizer"])
        self.sched.load_state_dict(ckpt["scheduler"])
        self.epoch, self.start_batch, self.step = ckpt["epoch"], ckpt["batch_in_epoch"], ckpt["step"]
        self.best, self.history = ckpt["best"], ckpt["history"]
        # Checkpoints from before the sums were saved restart the epoch mean at the resume point.
        self.epoch_loss = EpochLoss(**ckpt.get("epoch_train_loss", {}))
        set_rng_states(ckpt["rng"])
        if self.ctx.main:
            print(f"resumed {self.args.resume}: epoch {self.epoch} batch {self.start_batch} step {self.step}",
                  flush=True)

    def print_setup(self) -> None:
        m, a, c = self.model, self.args, self.ctx
        if not c.main:
            return
        if c.distributed:
            print(f"data parallel: {c.world} processes ({c.backend}, {c.device.type}), {a.batch_size // c.world} "
                  f"of every {a.batch_size} samples each", flush=True)
        print(f"model {a.model}: {sm.count_params(m)} params, "
              f"{sm.count_flops(m, m.spec.input_shape(1)) / 1e6:.2f} MFLOP/patch, input {a.input_norm}"
              f"(x*{m.scale:.4g}); train {len(self.train_set)} samples ({self.per_epoch} batches of "
              f"{a.batch_size}), val {len(self.val_set)} ({len(self.val_ids)} used); lr step every "
              f"{self.lr_step} steps", flush=True)

    # ------------------------------------------------------------------------------ checkpointing
    def state(self, ep: int, b: int) -> Dict:
        """Everything a resume at (epoch ep, batch b) needs, plus the export metadata."""
        m = self.model
        return {"format": CKPT_FORMAT, "model": self.args.model, "state_dict": m.state_dict(),
                "input_norm": {"mode": m.mode, "scale": m.scale},
                "meta": export_meta(m, self.grid, self.trained_on), "grid": self.grid,
                "optimizer": self.opt.state_dict(), "scheduler": self.sched.state_dict(), "epoch": ep,
                "batch_in_epoch": b, "batches_per_epoch": self.per_epoch, "step": self.step,
                "rng": rng_states(), "args": vars(self.args), "best": self.best, "history": self.history,
                "epoch_train_loss": {"sum": self.epoch_loss.sum, "steps": self.epoch_loss.steps},
                "world_size": self.ctx.world}

    def save_last(self, ep: int, b: int) -> None:
        if not self.ctx.main:  # every rank holds the same state; one writes it
            return
        save_checkpoint(os.path.join(self.args.out, "last.pth"), self.state(ep, b))
        self.last_ckpt = time.time()

    def save_best(self, ep: int, b: int, top1: float) -> None:
        if not self.ctx.main:
            return
        s = self.state(ep, b)
        s["meta"]["val_top1"] = top1
        s["meta"]["epochs"] = round(ep + b / self.per_epoch, 3)
        save_checkpoint(os.path.join(self.args.out, "best.pth"), s)

    # ------------------------------------------------------------------------------ logging
    def log(self, rec: Dict) -> None:
        if not self.ctx.main:
            return
        self.history.append(rec)
        with open(self.log_path, "a") as f:
            f.write(json.dumps(rec) + "\n")

    def log_progress(self, b: int, w: Window, now: float) -> None:
        if not self.ctx.main:
            return
        a, per_epoch = self.args, self.per_epoch
        elapsed = max(now - w.t0, 1e-9)
        sps = w.n * a.batch_size / elapsed
        left_ep = (per_epoch - b - 1) * a.batch_size / sps
        left_run = ((a.epochs - self.epoch - 1) * per_epoch + per_epoch - b - 1) * a.batch_size / sps
        budget = f" | budget left {fmt_time(a.time_budget * 60 - (now - self.t_start))}" \
            if a.time_budget > 0 else ""
        lr = self.opt.param_groups[0]["lr"]
        print(f"ep {self.epoch} {b + 1}/{per_epoch} step {self.step}: loss {w.loss / w.n:.4f} d+ "
              f"{w.dpos / w.n:.3f} d- {w.dneg / w.n:.3f} lr {lr:.2e} | {sps:.1f} pairs/s (data "
              f"{100 * w.data_s / elapsed:.0f}%) | epoch ETA {fmt_time(left_ep)} run ETA {fmt_time(left_run)}"
              f"{budget}", flush=True)
        self.log({"epoch": self.epoch, "batch": b + 1, "step": self.step, "train_loss": w.loss / w.n,
                  "train_dpos": w.dpos / w.n, "train_dneg": w.dneg / w.n, "pairs_per_s": sps,
                  "data_share": w.data_s / elapsed})

    # ------------------------------------------------------------------------------ validation
    def validate(self, ep: int, b: int, train_stats: Dict) -> None:
        """Validation record at (epoch ep, batch b); a new best top-1 is saved as best.pth. Rank 0 only
        (the others wait for it at their next collective)."""
        if not self.ctx.main:
            return
        v = evaluate(self.model, self.val_set, self.val_ids, self.args.batch_size, self.args, self.ctx.device)
        self.log({"epoch": ep, "batch": b, "step": self.step, "lr": self.opt.param_groups[0]["lr"],
                  **train_stats, **v})
        print(f"[val] ep {ep} step {self.step}: loss {v['val_loss']:.4f} top1@256 {v['val_top1_256']:.3f} "
              f"top1@1024 {v['val_top1_1024']:.3f} top1/pair {v['val_top1_pair']:.3f} d+ {v['val_dpos']:.3f} "
              f"d- {v['val_dneg']:.3f} ({v['val_s']:.1f} s)", flush=True)
        t = primary_top1(v)
        if t > self.best["val_top1"]:
            self.best = {"val_top1": t, "epoch": ep, "step": self.step}
            self.save_best(ep, b, t)

    # ------------------------------------------------------------------------------ training step
    def local_batches(self):
        """(batch index, this rank's samples, points and pair ids of the global batch, first row) of the
        current epoch from self.start_batch on: the global batch order of one process (a pure function of
        seed and epoch), sorted within each batch; rank r takes rows [r*B/W, (r+1)*B/W)."""
        a, c = self.args, self.ctx
        order = self.train_set.epoch_order(a.seed, self.epoch)
        n_local = a.batch_size // c.world
        lo = c.rank * n_local
        for b in range(self.start_batch, len(order) // a.batch_size):
            ids = np.sort(order[b * a.batch_size:(b + 1) * a.batch_size])
            batch = self.train_set.gather(ids[lo:lo + n_local])
            yield b, batch, (self.train_set.gather_meta(ids) if c.distributed else batch), lo

    def prepare_batch(self, batch: Dict[str, np.ndarray], meta: Optional[Dict[str, np.ndarray]] = None,
                      lo: int = 0):
        """(anchors, positives, negative mask of the global batch) on the device; the rolls are a pure
        function of (seed, step) and the row's place in the global batch."""
        rng = step_rng(self.args.seed, self.step)
        meta = batch if meta is None else meta
        a, p, _, _ = to_tensors(batch, rng if self.args.augment else None, lo, len(meta["pair"]))
        mask = negative_mask(torch.from_numpy(meta["points"]), torch.from_numpy(meta["pair"]),
                             self.args.mask_radius)
        dev = self.ctx.device
        return a.to(dev), p.to(dev), mask.to(dev)

    def train_step(self, a: torch.Tensor, p: torch.Tensor, mask: torch.Tensor) -> Tuple[float, float, float]:
        """One optimiser step on a batch (anchors and positives in one forward pass, so BatchNorm sees
        both); returns (loss, mean d+, mean hardest d-)."""
        args = self.args
        with torch.autocast(self.ctx.device.type, dtype=torch.bfloat16, enabled=args.bf16):
            d = self.forward_model(torch.cat([a, p]))
        d = d.float()
        da, dp_ = d[:len(a)], d[len(a):]
        if self.ctx.distributed:  # the loss over the global batch, the same on every rank
            da, dp_ = distributed.gather_rows(da), distributed.gather_rows(dp_)
        loss, dp, dn = contrastive_loss(da, dp_, mask, args.pos_margin, args.neg_margin,
                                        args.symmetric, all_negatives=self.step < args.warmup_steps)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        self.sched.step()
        self.step += 1
        return float(loss), float(dp), float(dn)

    # ------------------------------------------------------------------------------ loop
    def after_step(self, b: int, now: float) -> None:
        """Mid-epoch validation (--val-every) and the timed last.pth (--ckpt-minutes)."""
        a = self.args
        if a.val_every > 0 and self.step % a.val_every == 0 and b + 1 < self.per_epoch:
            self.validate(self.epoch, b + 1, {"train_loss_epoch_so_far": self.epoch_loss.mean()})
            self.model.train()
        if a.ckpt_minutes > 0 and now - self.last_ckpt > a.ckpt_minutes * 60:
            self.save_last(self.epoch, b + 1)

    def stop_reason(self) -> Optional[str]:
        a = self.args
        if a.max_steps > 0 and self.step >= a.max_steps:
            return f"max steps {a.max_steps}"
        # The wall clock is rank 0's: every rank must stop at the same step.
        if a.time_budget > 0 and distributed.agree(time.time() - self.t_start > a.time_budget * 60, self.ctx):
            return f"time budget {a.time_budget} min spent"
        return None

    def train_epoch(self) -> Optional[str]:
        """Trains from the current position to the end of the epoch (then validates and saves) or to a
        stop (then saves the position); returns the stop reason or None."""
        self.model.train()
        w = Window()
        b = self.start_batch
        stop = None
        t_data = time.time()
        for b, batch, meta, lo in self.local_batches():
            a, p, mask = self.prepare_batch(batch, meta, lo)
            w.data_s += time.time() - t_data
            loss, dp, dn = self.train_step(a, p, mask)
            w.add(loss, dp, dn)
            self.epoch_loss.sum += loss
            self.epoch_loss.steps += 1
            now = time.time()
            if self.step % self.args.log_every == 0:
                self.log_progress(b, w, now)
                w = Window()
            t_pause = time.time()  # validation and checkpoints do not count against samples/s
            self.after_step(b, now)
            w.t0 += time.time() - t_pause
            t_data = time.time()
            stop = self.stop_reason()
            if stop:
                break
        if stop and b + 1 < self.per_epoch:
            self.save_last(self.epoch, b + 1)
            return stop
        self.finish_epoch()
        return stop

    def finish_epoch(self) -> None:
        mean_loss = self.epoch_loss.mean()
        self.epoch += 1
        self.start_batch = 0
        self.epoch_loss = EpochLoss()  # before saving: the checkpoints stand at the new epoch's start
        self.validate(self.epoch, 0, {"train_loss_epoch": mean_loss})
        self.save_last(self.epoch, 0)

    def run(self) -> int:
        a = self.args
        if not self.resumed and a.val_every >= 0:
            self.validate(0, 0, {})  # the untrained baseline: first point of the curve
        stop = None
        while self.epoch < a.epochs and stop is None:
            stop = self.train_epoch()
        if not self.ctx.main:
            pass
        elif stop:
            print(f"stopped: {stop} at epoch {self.epoch} step {self.step}; resume with "
                  f"--resume {os.path.join(a.out, 'last.pth')}", flush=True)
        else:
            print(f"done: {a.epochs} epochs, {self.step} steps, best val top-1 {self.best['val_top1']:.3f} "
                  f"(epoch {self.best.get('epoch')})", flush=True)
        return 0


def train(args) -> int:
    torch.set_num_threads(args.threads)
    try:
        ctx = distributed.setup(args.device)
    except ValueError as e:
        fail(str(e))
    try:
        args, ckpt = session_args(args)
        return TrainingRun(args, ckpt, ctx).run()
    finally:
        distributed.teardown(ctx)


# ----------------------------------------------------------------------------------------- CLI
def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", help="training shards folder (index.json)")
    ap.add_argument("--val", help="validation shards folder (held-out scenes); default: last --val-fraction "
                                  "of the training pairs")
    ap.add_argument("--val-fraction", type=float, default=0.1)
    ap.add_argument("--val-samples", type=int, default=4096, help="validation pairs used per evaluation")
    ap.add_argument("--model", default="scnn-w8", choices=sm.MODELS)
    ap.add_argument("--input-norm", default="log1p", choices=("log1p", "linear", "none"))
    ap.add_argument("--out", help="checkpoint folder (last.pth, best.pth, log.jsonl)")
    ap.add_argument("--epochs", type=int, help=f"default {DEFAULTS['epochs']}")
    ap.add_argument("--batch-size", type=int, default=128)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--lr-step-epochs", type=int, default=5, help="halve the lr every K epochs (paper: 5)")
    ap.add_argument("--lr-step-steps", type=int, default=0, help="halve every K steps instead (> 0)")
    ap.add_argument("--lr-gamma", type=float, default=0.5)
    ap.add_argument("--weight-decay", type=float, default=0.0)
    ap.add_argument("--pos-margin", type=float, default=0.1)
    ap.add_argument("--neg-margin", type=float, default=1.4)
    ap.add_argument("--symmetric", type=int, default=1, help="1: also hardest anchor per positive")
    ap.add_argument("--mask-radius", type=float, default=0.1, help="same-pair negatives closer than this "
                                                                   "(metres) are masked")
    ap.add_argument("--warmup-steps", type=int, default=100,
                    help="first N steps average the negative term over all negatives (not the hardest)")
    ap.add_argument("--augment", type=int, default=1, help="1: random azimuth roll per patch")
    ap.add_argument("--bf16", action="store_true", help="bfloat16 autocast (AVX-512 BF16 CPUs)")
    ap.add_argument("--channels-last", action="store_true")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2, help="CPU threads per process")
    ap.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"),
                    help="auto: CUDA if available (under torchrun: GPU LOCAL_RANK, nccl), else CPU (gloo)")
    ap.add_argument("--time-budget", type=float, help="minutes; stop cleanly with a checkpoint after that")
    ap.add_argument("--ckpt-minutes", type=float, help=f"also save last.pth every N minutes "
                                                       f"(default {DEFAULTS['ckpt_minutes']})")
    ap.add_argument("--log-every", type=int, help=f"progress line every N steps (default {DEFAULTS['log_every']})")
    ap.add_argument("--val-every", type=int, help="also validate every N steps (default: per epoch only)")
    ap.add_argument("--max-steps", type=int, help="stop after N steps in total (benchmarks, smoke)")
    ap.add_argument("--trained-on", help="metadata string for the exported model")
    ap.add_argument("--resume", help="checkpoint to continue from (its arguments are reused)")
    ap.add_argument("--export", metavar="CKPT", help="export a checkpoint to TorchScript (--to)")
    ap.add_argument("--to", help="output .pt for --export")
    ap.add_argument("--smoke", action="store_true", help="2 training steps on --train, resume 1, export, check")
    return ap


def smoke(args) -> int:
    if not args.train:
        fail("--smoke needs --train SHARDS")
    with tempfile.TemporaryDirectory() as tmp:
        base = dict(vars(args), out=tmp, batch_size=8, val_samples=64, max_steps=2, log_every=1, epochs=1,
                    smoke=False, val=args.val)
        train(argparse.Namespace(**base))
        last = os.path.join(tmp, "last.pth")
        train(argparse.Namespace(**dict(vars(parser().parse_args([])), resume=last, max_steps=3, log_every=1,
                                        threads=args.threads)))
        meta = export_checkpoint(last, os.path.join(tmp, "smoke.pt"), "smoke test")
        print("smoke ok:", json.dumps(meta, sort_keys=True))
    return 0


def run(args) -> int:
    if (args.export or args.smoke) and int(os.environ.get("WORLD_SIZE", "1")) > 1:
        fail("--export and --smoke run in one process: start them without torchrun")
    if args.export:
        if not args.to:
            print("error: --export needs --to OUT.pt", file=sys.stderr)
            return 2
        print(json.dumps(export_checkpoint(args.export, args.to, args.trained_on), sort_keys=True))
        return 0
    if args.smoke:
        return smoke(args)
    if not args.resume and not args.train:
        print("error: --train SHARDS (or --resume CKPT) is required", file=sys.stderr)
        return 2
    return train(args)


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(args)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
