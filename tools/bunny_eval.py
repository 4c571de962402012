#!/usr/bin/python3
# SPDX-License-Identifier: BSD-3-Clause
"""Object-scale evidence on real range scans: the Stanford bunny (../shared/data/stanford_bunny).

Every pair of the 10 scans whose overlap is at least --min-overlap (fraction of each scan's points within
--overlap-distance of the other, ground truth from bun.conf; the smaller of the two fractions) is registered
with spherenet_register as users run it, for each method: SCNN and FPFH, each with the automatic scale and
with --preset object. A pair is registered when RRE < 5 deg and RTE < 5% of the object size (the diagonal of
the merged reconstruction's bounding box). Prints a markdown table; --out keeps the per-pair CSV.

usage: tools/bunny_eval.py [--build build] [--data ../shared/data/stanford_bunny] [--out DIR] [--models A.pt,B.pt]

--models adds "SCNN auto <model>" rows: the automatic scale with that model file (--model), for the model card's
model x domain table.
"""
from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import torch

METHODS = [("SCNN auto", ["--descriptor", "scnn"]), ("SCNN --preset object", ["--descriptor", "scnn", "--preset", "object"]),
           ("FPFH auto", ["--descriptor", "fpfh"]), ("FPFH --preset object", ["--descriptor", "fpfh", "--preset", "object"]),
           ("SCNN auto --icp", ["--descriptor", "scnn", "--icp"]), ("FPFH auto --icp", ["--descriptor", "fpfh", "--icp"])]


def read_ply_xyz(path: str) -> torch.Tensor:
    """x, y, z of the vertex element of an ASCII PLY (the bunny scans; other elements are skipped)."""
    with open(path, "r", encoding="ascii", errors="replace") as f:
        lines = f.read().splitlines()
    if not lines or lines[0].strip() != "ply" or not any(l.startswith("format ascii") for l in lines[:3]):
        raise SystemExit(f"{path}: not an ASCII PLY")
    n, props, in_vertex, body = 0, [], False, 0
    for i, line in enumerate(lines):
        w = line.split()
        if not w:
            continue
        if w[0] == "element":
            in_vertex = w[1] == "vertex"
            if in_vertex:
                n = int(w[2])
        elif w[0] == "property" and in_vertex:
            props.append(w[-1])
        elif w[0] == "end_header":
            body = i + 1
            break
    ix, iy, iz = props.index("x"), props.index("y"), props.index("z")
    rows = [lines[body + k].split() for k in range(n)]
    return torch.tensor([[float(r[ix]), float(r[iy]), float(r[iz])] for r in rows], dtype=torch.float64)


def read_conf(path: str) -> dict:
    """bun.conf: 'bmesh FILE tx ty tz qx qy qz qw' -> scan-to-world 4x4 [R(q)^T | t] (convention in the README)."""
    poses = {}
    with open(path) as f:
        for line in f:
            w = line.split()
            if len(w) == 9 and w[0] == "bmesh":
                tx, ty, tz, qx, qy, qz, qw = map(float, w[2:])
                n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
                qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
                R = torch.tensor([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                                  [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                                  [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]],
                                 dtype=torch.float64)
                T = torch.eye(4, dtype=torch.float64)
                T[:3, :3] = R.T
                T[:3, 3] = torch.tensor([tx, ty, tz], dtype=torch.float64)
                poses[w[1]] = T
    return poses


def fraction_within(a: torch.Tensor, b: torch.Tensor, dist: float, samples: int = 4000) -> float:
    """Fraction of the points of a with a point of b within dist: exact search for an evenly strided sample
    of `samples` points of a (the fraction to about +-1%)."""
    a = a[::max(1, a.shape[0] // samples)]
    hits = 0
    for k in range(0, a.shape[0], 1024):
        d = torch.cdist(a[k:k + 1024].float(), b.float())
        hits += int((d.min(dim=1).values <= dist).sum())
    return hits / max(1, a.shape[0])


def transform(T: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    return p @ T[:3, :3].T + T[:3, 3]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--build", default=os.path.join(root, "build"))
    ap.add_argument("--data", default=os.path.join(root, "..", "shared", "data", "stanford_bunny"))
    ap.add_argument("--out", default="")
    ap.add_argument("--min-overlap", type=float, default=0.3)
    ap.add_argument("--overlap-distance", type=float, default=0.002, help="m")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--methods", default="", help="comma-separated method labels to run (default: all)")
    ap.add_argument("--models", default="", help="comma-separated model files: one 'SCNN auto <name>' row each")
    ap.add_argument("--extra", default="", help="more spherenet_register arguments for the SCNN rows, e.g. "
                                                 "'--front-end reference'")
    ap.add_argument("--extra-all", default="", help="more spherenet_register arguments for every row, e.g. "
                                                     "'--estimator ransac'")
    args = ap.parse_args()
    methods = [m for m in METHODS if not args.methods or m[0] in args.methods.split(",")]
    for model in filter(None, args.models.split(",")):
        name = os.path.splitext(os.path.basename(model))[0]
        methods.append((f"SCNN auto {name}", ["--descriptor", "scnn", "--model", os.path.abspath(model)]))
    torch.set_num_threads(max(1, os.cpu_count() or 1))
    reg = os.path.join(args.build, "spherenet_register")
    data = os.path.join(args.data, "data")
    if not os.path.isfile(reg):
        raise SystemExit(f"{reg} not found (build first)")
    poses = read_conf(os.path.join(data, "bun.conf"))
    names = sorted(poses)
    clouds = {n: read_ply_xyz(os.path.join(data, n)) for n in names}
    recon = read_ply_xyz(os.path.join(args.data, "reconstruction", "bun_zipper.ply"))
    size = float((recon.max(dim=0).values - recon.min(dim=0).values).norm())
    rte_limit = 0.05 * size

    pairs = []
    for a, b in itertools.combinations(names, 2):
        T_a_b = torch.linalg.inv(poses[a]) @ poses[b]  # maps scan b into scan a's frame
        pb = transform(T_a_b, clouds[b])
        ov = min(fraction_within(pb, clouds[a], args.overlap_distance),
                 fraction_within(clouds[a], pb, args.overlap_distance))
        if ov >= args.min_overlap:
            pairs.append((b, a, ov, T_a_b))
    print(f"object size {size:.3f} m (RTE limit {rte_limit * 1000:.1f} mm); {len(pairs)} of "
          f"{len(names) * (len(names) - 1) // 2} scan pairs have >= {args.min_overlap:.0%} overlap", file=sys.stderr)

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (src, tgt, ov, T) in enumerate(pairs):
            gt = os.path.join(tmp, "gt.txt")
            with open(gt, "w") as f:
                f.write("\n".join(" ".join(f"{v:.12g}" for v in row) for row in T.tolist()) + "\n")
            for label, flags in methods:
                out = os.path.join(tmp, "r.json")
                cmd = [reg, os.path.join(data, src), os.path.join(data, tgt), "--gt", gt, "--output", out, *flags]
                if args.threads:
                    cmd += ["--threads", str(args.threads)]
                if args.extra and "scnn" in flags:
                    cmd += args.extra.split()
                cmd += args.extra_all.split()
                t0 = time.time()
                p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                seconds = time.time() - t0
                r = json.load(open(out)) if p.returncode in (0, 4) and os.path.exists(out) else {}
                rre, rte = r.get("rre_deg", float("inf")), r.get("rte_m", float("inf"))
                ok = bool(r.get("converged")) and rre < 5.0 and rte < rte_limit
                rows.append({"source": src, "target": tgt, "overlap": round(ov, 3), "method": label,
                             "radius_m": r.get("radius_m", ""), "rre_deg": rre, "rte_m": rte, "registered": int(ok),
                             "trusted": int(bool(r.get("trusted"))), "confidence": r.get("confidence", 0.0),
                             "seconds": round(seconds, 2)})
                if os.path.exists(out):
                    os.remove(out)
            print(f"pair {i + 1}/{len(pairs)} {src} -> {tgt} done", file=sys.stderr)

    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "bunny_pairs.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()) if rows else ["method"])
            w.writeheader()
            w.writerows(rows)
    print(f"| method | R (m) | registered (RRE < 5 deg, RTE < {rte_limit * 1000:.0f} mm) | RR % | trusted | "
          f"trusted and wrong | median RRE (deg) | median s/pair |")
    print("|---|---|---|---|---|---|---|---|")
    for label, _ in methods:
        rs = [r for r in rows if r["method"] == label]
        if not rs:
            continue
        reg_n = sum(r["registered"] for r in rs)
        radii = sorted({r["radius_m"] for r in rs if r["radius_m"] != ""})
        rres = sorted(r["rre_deg"] for r in rs)
        secs = sorted(r["seconds"] for r in rs)
        wrong_trusted = sum(1 for r in rs if r["trusted"] and not r["registered"])
        radius = ", ".join(f"{x:.3g}" for x in radii)
        print(f"| {label} | {radius} | {reg_n}/{len(rs)} | {100.0 * reg_n / len(rs):.0f} | "
              f"{sum(r['trusted'] for r in rs)} | {wrong_trusted} | {rres[len(rres) // 2]:.2f} | "
              f"{secs[len(secs) // 2]:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
