#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Where registrations are lost: the true correspondences each pair's descriptors offer (issue 11).

Reads the descriptor cache a spherenet_benchmark run wrote (--cache DIR) and the dataset's ground truth, and
counts per pair the mutual nearest neighbours (the list RANSAC and the graph estimators start from) and the
top-k candidates of both directions (what `--mac-verify-candidates k` verifies over) that lie within the
threshold of each other under the GT pose. With benchmark run folders (--runs), it tabulates the pairs each
run registered against the number of true mutual matches, so a table says how many failures no estimator
over the mutual matches could fix (a pose needs 3 true matches, and in practice several more).

  tools/candidate_ceiling.py --dataset ROOT --cache DIR [--benchmark 3DLoMatch] [--max-pairs N]
                               [--runs RUN_DIR...] [--csv OUT.csv] [--threshold 0.05] [--k 3]

Only numpy is needed (Debian: python3-numpy). Pairs are taken in gt.log order, scenes sorted, the first
--max-pairs per benchmark, as spherenet_benchmark --max-pairs takes them. Consecutive pairs (j - i <= 1) are
left out of the tables, as the official RR leaves them out. A run column shows "-" where the run did not
evaluate that setting (method, keypoints, noise, benchmark).
"""
import argparse
import csv
import glob
import os
import struct
import sys

import numpy as np

MAGIC = b"SNFEAT01"


def read_feat(path):
    """One cache entry: (key, keypoints n x 3, descriptors n x d), the layout of src/eval/benchmark.cpp."""
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            return None
        (klen,) = struct.unpack("<Q", f.read(8))
        key = f.read(klen).decode()
        n, dim = struct.unpack("<qq", f.read(16))
        f.read(8)  # describe seconds
        kp = np.frombuffer(f.read(12 * n), dtype=np.float32).reshape(n, 3)
        desc = np.frombuffer(f.read(4 * n * dim), dtype=np.float32).reshape(n, dim)
    return key, kp, desc


def cache_index(cache_dir):
    """(fragment path, method, keypoints, noise) -> cache file, for unrotated random-keypoint entries."""
    index = {}
    for path in glob.glob(os.path.join(cache_dir, "*.feat")):
        with open(path, "rb") as f:
            if f.read(8) != MAGIC:
                continue
            (klen,) = struct.unpack("<Q", f.read(8))
            parts = f.read(klen).decode().split("|")
        fields = dict(p.split("=", 1) for p in parts if "=" in p and p.split("=", 1)[0] in ("kp", "rot", "kpfile"))
        if fields.get("rot") != "0" or fields.get("kpfile") != "random":
            continue
        noise = parts[-3]
        index[(os.path.realpath(parts[1]), parts[2], int(fields["kp"]), noise)] = path
    return index


def read_gt_log(path):
    rows = [r for r in open(path).read().split("\n") if r.strip()]
    out = []
    for k in range(0, len(rows) - 4, 5):
        i, j = (int(x) for x in rows[k].split()[:2])
        out.append((i, j, np.array([[float(x) for x in rows[k + r].split()] for r in range(1, 5)])))
    return out


def gt_pairs(root, benchmark, max_pairs):
    gt_dir = os.path.join(root, "gt_result", benchmark)
    if not os.path.isdir(gt_dir):
        sys.exit("candidate_ceiling: no %s ground truth at %s (expected the 3DMatch layout)" % (benchmark, gt_dir))
    pairs = []
    for scene in sorted(os.listdir(gt_dir)):
        log = os.path.join(gt_dir, scene, "gt.log")
        if os.path.exists(log):
            pairs += [(scene, i, j, T) for i, j, T in read_gt_log(log)]
    return pairs[:max_pairs] if max_pairs > 0 else pairs


def nearest(dist, k):
    """Indices of the k smallest entries per row, in ascending distance (ties: lower index)."""
    part = np.argpartition(dist, k, axis=1)[:, : k + 1] if dist.shape[1] > k + 1 else np.tile(
        np.arange(dist.shape[1]), (dist.shape[0], 1))
    order = np.lexsort((part, np.take_along_axis(dist, part, axis=1)), axis=1)
    return np.take_along_axis(part, order, axis=1)[:, :k]


def pair_counts(ps, ds, pt, dt, T, threshold, k):
    """Mutual matches, their true ones, and the true ones among the top-k candidates of both directions."""
    a2 = (ds.astype(np.float32) ** 2).sum(1)[:, None]
    b2 = (dt.astype(np.float32) ** 2).sum(1)[None, :]
    dist = np.maximum(a2 + b2 - np.float32(2) * (ds @ dt.T), np.float32(0))
    st = nearest(dist, k)
    ts = nearest(dist.T, k)
    mutual = np.nonzero(ts[st[:, 0], 0] == np.arange(len(ps)))[0]
    moved = ps.astype(np.float64) @ T[:3, :3].T + T[:3, 3]

    def true(si, ti):
        return np.linalg.norm(moved[si] - pt[ti], axis=1) < threshold

    n_s, n_t = len(ps), len(pt)
    src = np.concatenate([np.repeat(np.arange(n_s), k), ts.reshape(-1)])
    tgt = np.concatenate([st.reshape(-1), np.repeat(np.arange(n_t), k)])
    keys = np.unique(src.astype(np.int64) * n_t + tgt)
    src, tgt = keys // n_t, keys % n_t
    return len(mutual), int(true(mutual, st[mutual, 0]).sum()), len(keys), int(true(src, tgt).sum())


def noise_number(label):
    """The paper's noise type of a cache key's noise label ("none" -> 0, "noise2(a=0.05)" -> 2)."""
    return 0 if label == "none" else int(label[len("noise")])


def registered_by(run_dirs):
    """run name -> {(method, kp, noise type, benchmark, scene, i, j): registered}."""
    out = {}
    for d in run_dirs:
        reg = {}
        if not os.path.isfile(os.path.join(d, "pairs.csv")):
            sys.exit("candidate_ceiling: %s has no pairs.csv (not a spherenet_benchmark --out folder)" % d)
        with open(os.path.join(d, "pairs.csv")) as f:
            for p in csv.DictReader(f):
                if p["evaluated"] == "1":
                    key = (p["method"], int(p["keypoints"]), int(p["noise"]), p["benchmark"], p["scene"], int(p["i"]),
                           int(p["j"]))
                    reg[key] = p["registered"] == "1"
        out[os.path.basename(os.path.normpath(d))] = reg
    return out


BINS = [(0, 2), (3, 5), (6, 9), (10, 14), (15, 24), (25, None)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--cache", required=True)
    ap.add_argument("--benchmark", default="3DLoMatch")
    ap.add_argument("--max-pairs", type=int, default=0)
    ap.add_argument("--runs", nargs="*", default=[])
    ap.add_argument("--csv")
    ap.add_argument("--threshold", type=float, default=0.05, help="true correspondence distance under the GT (m)")
    ap.add_argument("--k", type=int, default=3, help="candidates per keypoint and direction")
    args = ap.parse_args()

    index = cache_index(args.cache)
    settings = sorted({(m, kp, noise) for (_, m, kp, noise) in index})
    if not settings:
        sys.exit("candidate_ceiling: no usable entries in " + args.cache)
    pairs = gt_pairs(args.dataset, args.benchmark, args.max_pairs)
    runs = registered_by(args.runs)
    rows = []
    for method, kp, noise in settings:
        for scene, i, j, T in pairs:
            frag = lambda n: os.path.realpath(os.path.join(args.dataset, "fragments", scene, "cloud_bin_%d.ply" % n))
            src, tgt = index.get((frag(j), method, kp, noise)), index.get((frag(i), method, kp, noise))
            if src is None or tgt is None:
                continue
            _, ps, ds = read_feat(src)
            _, pt, dt = read_feat(tgt)
            n_mutual, true_mutual, n_cand, true_cand = pair_counts(ps, ds, pt, dt, T, args.threshold, args.k)
            rows.append(dict(method=method, keypoints=kp, noise=noise, benchmark=args.benchmark, scene=scene, i=i,
                             j=j, consecutive=int(j - i <= 1), mutual=n_mutual, true_mutual=true_mutual,
                             candidates=n_cand, true_candidates=true_cand))
            print("  %s %s %d %d: mutual %d (true %d), top-%d candidates %d (true %d)" % (
                method, scene, i, j, n_mutual, true_mutual, args.k, n_cand, true_cand), file=sys.stderr)
    if not rows:
        sys.exit("candidate_ceiling: no pair of %s has both fragments in %s" % (args.benchmark, args.cache))
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)
    for method, kp, noise in settings:
        sel = [r for r in rows if (r["method"], r["keypoints"], r["noise"]) == (method, kp, noise) and not r["consecutive"]]
        if not sel:
            continue
        print("\n%s, %d keypoints, %s, %s: %d non-consecutive pairs; median true mutual matches %d, true top-%d "
              "candidates %d" % (method, kp, noise, args.benchmark, len(sel), np.median([r["true_mutual"] for r in sel]),
                                 args.k, np.median([r["true_candidates"] for r in sel])))
        print("\n| true mutual matches | pairs | median true top-%d candidates | %s |" % (args.k, " | ".join(runs) or "-"))
        print("|---|---|---|%s" % ("---|" * max(1, len(runs))))
        for lo, hi in BINS:
            b = [r for r in sel if r["true_mutual"] >= lo and (hi is None or r["true_mutual"] <= hi)]
            if not b:
                continue
            cells = []
            for name, reg in runs.items():
                keys = [(method, kp, noise_number(noise), args.benchmark, r["scene"], r["i"], r["j"]) for r in b]
                cells.append(str(sum(reg[k] for k in keys if k in reg)) if any(k in reg for k in keys) else "-")
            label = "%d-%d" % (lo, hi) if hi is not None else ">= %d" % lo
            print("| %s | %d | %d | %s |" % (label, len(b), np.median([r["true_candidates"] for r in b]),
                                             " | ".join(cells) or "-"))


if __name__ == "__main__":
    main()
