"""Train a SphereNet spherical CNN on patch-pair shards (build/spherenet_patches), CPU, with resume.

  /usr/bin/python3 training/train.py --train SHARDS --val VAL_SHARDS --model scnn-w8 --out runs/w8 \
      --epochs 30 --time-budget 50
  /usr/bin/python3 training/train.py --resume runs/w8/last.pth --time-budget 50      # continues exactly
  /usr/bin/python3 training/train.py --export runs/w8/best.pth --to models/spherenet_default.pt
  /usr/bin/python3 training/train.py --smoke --train SHARDS                          # 2 steps + export

Model: the registry net (spherenet_models.build) inside InputNorm, which maps the raw vote sums the C++
runtime feeds (each grid sums to points_per_patch) to log1p(x * cells / points_per_patch): mean cell
value 1 before the log, and the log tames the dense cells near the surface. It is elementwise, so the
azimuth-roll invariance of the net is kept. The exported TorchScript file is that wrapper.

Loss (SPHERENET_NOTES.md "Loss and training"): descriptors are L2-normalised by the net; d+_i = |a_i - p_i|;
d-_i = min_{j != i} |a_i - p_j| (hardest in batch); with --symmetric (default) also the hardest anchor for
every positive, min_{j != i} |a_j - p_i|, averaged with the first. Negatives j of the same pair whose anchor
lies within --mask-radius of anchor i are masked (a safety net: the export spaces anchors >= 10 cm apart).
L = mean(relu(d+ - 0.1)) + mean(relu(1.4 - d-)). Anchor and positive go through one forward pass (2B
patches) so BatchNorm sees both. Augmentation: an independent random whole-bin roll along azimuth for
every anchor and every positive (the LRF's azimuth is arbitrary at test time too).

Data order and augmentation are pure functions of (seed, epoch, step), so --resume needs only the
position; the checkpoint also carries model, optimizer, scheduler and RNG states and the arguments.

Checkpoint (torch.save dict): {"format": 1, "model": registry name, "state_dict": InputNorm state
(keys "net.*"), "input_norm": {...}, "meta": {export metadata}, "optimizer", "scheduler", "epoch",
"batch_in_epoch", "step", "rng", "args", "best", "history"}. export_model.py's --checkpoint CLI cannot
load it (it builds the bare registry net, which would drop the input normalisation; it fails on the
"net." keys): export with --export here.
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
from typing import Dict, List, Optional

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import export_model  # noqa: E402
import shards as shards_mod  # noqa: E402
import spherenet_models as sm  # noqa: E402

CKPT_FORMAT = 1


def fail(msg: str):
    """User-fixable input error: message on stderr, exit status 2."""
    print(f"error: {msg}", file=sys.stderr)
    raise SystemExit(2)


# ----------------------------------------------------------------------------------------- model
class InputNorm(nn.Module):
    """Raw vote sums -> log1p(x * scale) (mode "log1p"), x * scale ("linear") or x ("none"), then `net`."""

    def __init__(self, net: nn.Module, scale: float, mode: str = "log1p"):
        super().__init__()
        if mode not in ("log1p", "linear", "none"):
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


def norm_scale(grid: Dict) -> float:
    """cells per channel / points per patch: the mean cell value of the whole-sphere channel becomes 1."""
    n_r = int(grid["n_r"]) // 3 if grid["msf"] else int(grid["n_r"])
    return n_r * int(grid["n_theta"]) * int(grid["n_phi"]) / float(grid["points_per_patch"])


def build_model(name: str, grid: Dict, mode: str) -> InputNorm:
    net = sm.build(name)
    s = net.spec
    if bool(s.msf) != bool(grid["msf"]) or (s.n_r, s.n_theta, s.n_phi) != (
            int(grid["n_r"]), int(grid["n_theta"]), int(grid["n_phi"])):
        fail(f"model {name} (msf={s.msf}, bins {s.n_r}x{s.n_theta}x{s.n_phi}) does not "
                         f"match the shards' grid {grid}")
    model = InputNorm(net, norm_scale(grid), mode)
    model.spec = s  # plain attribute (not scripted) so export_model.default_meta works on the wrapper
    return model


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


def to_tensors(batch: Dict[str, np.ndarray], augment_rng: Optional[np.random.Generator]):
    a = torch.from_numpy(batch["anchor"])
    p = torch.from_numpy(batch["positive"])
    if augment_rng is not None:
        n_phi = a.size(-1)
        a = roll_azimuth(a, torch.from_numpy(augment_rng.integers(0, n_phi, len(a))))
        p = roll_azimuth(p, torch.from_numpy(augment_rng.integers(0, n_phi, len(p))))
    return a, p, torch.from_numpy(batch["points"]), torch.from_numpy(batch["pair"])


def step_rng(seed: int, step: int) -> np.random.Generator:
    return np.random.default_rng([seed, step, 0xA06])


# ----------------------------------------------------------------------------------------- eval
@torch.no_grad()
def descriptors(model: nn.Module, data: shards_mod.ShardSet, ids: np.ndarray, chunk: int = 512):
    model.eval()
    out_a, out_p, pts, pid = [], [], [], []
    for s in range(0, len(ids), chunk):
        b = data.gather(ids[s:s + chunk])
        a, p, x, i = to_tensors(b, None)
        d = model(torch.cat([a, p]))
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


def evaluate(model: nn.Module, val: shards_mod.ShardSet, ids: np.ndarray, batch: int, args) -> Dict:
    t0 = time.time()
    a, p, x, pid = descriptors(model, val, ids)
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
    s = model.spec
    return {"format": 1, "name": s.name, "radius": float(grid["radius"]), "n_r": int(grid["n_r"]),
            "n_theta": int(grid["n_theta"]), "n_phi": int(grid["n_phi"]), "msf": bool(grid["msf"]),
            "points_per_patch": int(grid["points_per_patch"]), "descriptor_dim": int(s.descriptor_dim),
            "flops_per_patch": sm.count_flops(model, s.input_shape(1)), "params": sm.count_params(model),
            "input_norm": f"{model.mode}(x*{model.scale:.6g})", "trained_on": trained_on}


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


# ----------------------------------------------------------------------------------------- training
RESUME_OVERRIDES = ("epochs", "time_budget", "ckpt_minutes", "log_every", "val_every", "max_steps", "out")
SESSION_ONLY = ("time_budget", "max_steps")
DEFAULTS = {"epochs": 30, "time_budget": 0.0, "ckpt_minutes": 10.0, "log_every": 20, "val_every": 0,
            "max_steps": 0, "out": None}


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


def train(args) -> int:
    torch.set_num_threads(args.threads)
    ckpt = None
    if args.resume:
        ckpt = load_checkpoint(args.resume)
        saved = vars(parser().parse_args([]))  # options added since the checkpoint get their defaults
        saved.update(ckpt["args"])
        for k in RESUME_OVERRIDES:  # everything else continues as it was
            if getattr(args, k) is not None:
                saved[k] = getattr(args, k)
            elif k in SESSION_ONLY:     # limits of one session are not inherited
                saved[k] = None
        saved["resume"] = args.resume
        saved["threads"] = args.threads
        args = argparse.Namespace(**saved)
    for k, v in DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if not args.out:
        fail("--out DIR is required")
    os.makedirs(args.out, exist_ok=True)

    train_set, val_set = load_data(args)
    grid = train_set.grid
    if len(train_set) < args.batch_size:
        fail(f"{len(train_set)} training samples < batch size {args.batch_size}")
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    random.seed(args.seed)
    model = build_model(args.model, grid, args.input_norm)
    model.net.channels_last = args.channels_last
    opt = torch.optim.Adam(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    per_epoch = len(train_set) // args.batch_size
    lr_step = args.lr_step_steps if args.lr_step_steps > 0 else max(1, args.lr_step_epochs * per_epoch)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=lr_step, gamma=args.lr_gamma)
    epoch, start_batch, step = 0, 0, 0
    best = {"val_top1": -1.0}
    history: List[Dict] = []
    if ckpt is not None:
        model.load_state_dict(ckpt["state_dict"])
        opt.load_state_dict(ckpt["optimizer"])
        sched.load_state_dict(ckpt["scheduler"])
        epoch, start_batch, step = ckpt["epoch"], ckpt["batch_in_epoch"], ckpt["step"]
        best, history = ckpt["best"], ckpt["history"]
        set_rng_states(ckpt["rng"])
        print(f"resumed {args.resume}: epoch {epoch} batch {start_batch} step {step}", flush=True)
    val_ids = val_set.fixed_sample(args.val_samples, seed=args.seed)
    trained_on = args.trained_on or f"{os.path.abspath(args.train)} ({len(train_set)} samples)"
    print(f"model {args.model}: {sm.count_params(model)} params, "
          f"{sm.count_flops(model, model.spec.input_shape(1)) / 1e6:.2f} MFLOP/patch, input {args.input_norm}"
          f"(x*{model.scale:.4g}); train {len(train_set)} samples ({per_epoch} batches of {args.batch_size}), "
          f"val {len(val_set)} ({len(val_ids)} used); lr step every {lr_step} steps", flush=True)

    t_start = time.time()
    last_ckpt = t_start
    log_path = os.path.join(args.out, "log.jsonl")

    def state(ep: int, b: int) -> Dict:
        return {"format": CKPT_FORMAT, "model": args.model, "state_dict": model.state_dict(),
                "input_norm": {"mode": model.mode, "scale": model.scale},
                "meta": export_meta(model, grid, trained_on), "grid": grid,
                "optimizer": opt.state_dict(), "scheduler": sched.state_dict(), "epoch": ep,
                "batch_in_epoch": b, "batches_per_epoch": per_epoch, "step": step, "rng": rng_states(),
                "args": vars(args), "best": best, "history": history}

    def log(rec: Dict) -> None:
        history.append(rec)
        with open(log_path, "a") as f:
            f.write(json.dumps(rec) + "\n")

    def validate(ep: int, b: int, train_stats: Dict) -> None:
        nonlocal best
        v = evaluate(model, val_set, val_ids, args.batch_size, args)
        rec = {"epoch": ep, "batch": b, "step": step, "lr": opt.param_groups[0]["lr"], **train_stats, **v}
        log(rec)
        t = primary_top1(v)
        print(f"[val] ep {ep} step {step}: loss {v['val_loss']:.4f} top1@256 {v['val_top1_256']:.3f} "
              f"top1@1024 {v['val_top1_1024']:.3f} top1/pair {v['val_top1_pair']:.3f} d+ {v['val_dpos']:.3f} "
              f"d- {v['val_dneg']:.3f} ({v['val_s']:.1f} s)", flush=True)
        if t > best["val_top1"]:
            best = {"val_top1": t, "epoch": ep, "step": step}
            s = state(ep, b)
            s["meta"]["val_top1"] = t
            s["meta"]["epochs"] = round(ep + b / per_epoch, 3)
            save_checkpoint(os.path.join(args.out, "best.pth"), s)

    if ckpt is None and args.val_every >= 0:
        validate(0, 0, {})  # the untrained baseline: first point of the curve
    stop_reason = None
    while epoch < args.epochs and stop_reason is None:
        model.train()
        win_loss, win_dp, win_dn, win_n, win_t = 0.0, 0.0, 0.0, 0, time.time()
        ep_loss, ep_n = 0.0, 0
        b = start_batch
        win_data = 0.0
        t_data = time.time()
        for b, batch in train_set.batches(args.seed, epoch, args.batch_size, start_batch):
            rng = step_rng(args.seed, step)
            a, p, x, pid = to_tensors(batch, rng if args.augment else None)
            mask = negative_mask(x, pid, args.mask_radius)
            win_data += time.time() - t_data
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.bf16):
                d = model(torch.cat([a, p]))
            d = d.float()
            loss, dp, dn = contrastive_loss(d[:len(a)], d[len(a):], mask, args.pos_margin, args.neg_margin,
                                            args.symmetric, all_negatives=step < args.warmup_steps)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            lv = float(loss)
            win_loss += lv; win_dp += float(dp); win_dn += float(dn); win_n += 1
            ep_loss += lv; ep_n += 1
            now = time.time()
            if step % args.log_every == 0:
                sps = win_n * args.batch_size / max(now - win_t, 1e-9)
                left_ep = (per_epoch - b - 1) * args.batch_size / sps
                left_run = ((args.epochs - epoch - 1) * per_epoch + per_epoch - b - 1) * args.batch_size / sps
                budget = f" | budget left {fmt_time(args.time_budget * 60 - (now - t_start))}" \
                    if args.time_budget > 0 else ""
                print(f"ep {epoch} {b + 1}/{per_epoch} step {step}: loss {win_loss / win_n:.4f} d+ "
                      f"{win_dp / win_n:.3f} d- {win_dn / win_n:.3f} lr {opt.param_groups[0]['lr']:.2e} | "
                      f"{sps:.1f} pairs/s (data {100 * win_data / max(now - win_t, 1e-9):.0f}%) | epoch ETA {fmt_time(left_ep)} run ETA {fmt_time(left_run)}{budget}",
                      flush=True)
                log({"epoch": epoch, "batch": b + 1, "step": step, "train_loss": win_loss / win_n,
                     "train_dpos": win_dp / win_n, "train_dneg": win_dn / win_n, "pairs_per_s": sps,
                     "data_share": win_data / max(now - win_t, 1e-9)})
                win_loss, win_dp, win_dn, win_n, win_t, win_data = 0.0, 0.0, 0.0, 0, time.time(), 0.0
            t_pause = time.time()  # validation and checkpoints do not count against samples/s
            if args.val_every > 0 and step % args.val_every == 0 and b + 1 < per_epoch:
                validate(epoch, b + 1, {"train_loss_epoch_so_far": ep_loss / max(ep_n, 1)})
                model.train()
            if args.ckpt_minutes > 0 and now - last_ckpt > args.ckpt_minutes * 60:
                save_checkpoint(os.path.join(args.out, "last.pth"), state(epoch, b + 1))
                last_ckpt = time.time()
            win_t += time.time() - t_pause
            t_data = time.time()
            if args.max_steps > 0 and step >= args.max_steps:
                stop_reason = f"max steps {args.max_steps}"
            elif args.time_budget > 0 and time.time() - t_start > args.time_budget * 60:
                stop_reason = f"time budget {args.time_budget} min spent"
            if stop_reason:
                break
        if stop_reason and b + 1 < per_epoch:
            save_checkpoint(os.path.join(args.out, "last.pth"), state(epoch, b + 1))
            break
        epoch += 1
        start_batch = 0
        validate(epoch, 0, {"train_loss_epoch": ep_loss / max(ep_n, 1)})
        save_checkpoint(os.path.join(args.out, "last.pth"), state(epoch, 0))
        last_ckpt = time.time()
    if stop_reason:
        print(f"stopped: {stop_reason} at epoch {epoch} step {step}; resume with "
              f"--resume {os.path.join(args.out, 'last.pth')}", flush=True)
    else:
        print(f"done: {args.epochs} epochs, {step} steps, best val top-1 {best['val_top1']:.3f} "
              f"(epoch {best.get('epoch')})", flush=True)
    return 0


# ----------------------------------------------------------------------------------------- export
def load_checkpoint(path: str):
    try:
        ckpt = torch.load(path, map_location="cpu")
    except Exception as e:  # noqa: BLE001 - any unreadable file is the user's input error
        fail(f"cannot read checkpoint {path}: {e}")
    if not isinstance(ckpt, dict) or ckpt.get("format") != CKPT_FORMAT or "input_norm" not in ckpt:
        fail(f"{path} is not a train.py checkpoint")
    return ckpt


def load_checkpoint_model(path: str) -> (InputNorm, Dict):
    ckpt = load_checkpoint(path)
    model = build_model(ckpt["model"], ckpt["grid"], ckpt["input_norm"]["mode"])
    model.load_state_dict(ckpt["state_dict"])
    return model.eval(), ckpt


def export_checkpoint(path: str, out: str, trained_on: Optional[str] = None) -> Dict:
    model, ckpt = load_checkpoint_model(path)
    meta = dict(ckpt["meta"])
    meta.setdefault("epochs", round(ckpt["epoch"] + ckpt["batch_in_epoch"] / ckpt["batches_per_epoch"], 3))
    if "val_top1" not in meta and ckpt["best"].get("val_top1", -1.0) >= 0:
        meta["val_top1"] = ckpt["best"]["val_top1"]  # best so far (this may be last.pth)
    meta["step"] = ckpt["step"]
    if trained_on:
        meta["trained_on"] = trained_on
    export_model.export(model, meta, out)
    # Check the file: same output as the eager model, and invariant to an azimuth roll of the input.
    scripted = torch.jit.load(out, map_location="cpu")
    g = torch.Generator().manual_seed(0)
    x = torch.rand(*export_model.input_shape(meta, 4), generator=g) * 2.0
    with torch.no_grad():
        ref, got = model(x), scripted(x)
        rolled = scripted(torch.roll(x, shifts=7, dims=-1))
    if not torch.allclose(ref, got, atol=1e-5) or not torch.allclose(got, rolled, atol=1e-4):
        fail(f"exported {out} does not reproduce the checkpoint or is not azimuth "
                         f"invariant (max diff {float((ref - got).abs().max()):.2e} / "
                         f"{float((got - rolled).abs().max()):.2e})")
    return export_model.read_meta(out)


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
    ap.add_argument("--threads", type=int, default=2)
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


def main(argv=None) -> int:
    args = parser().parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
