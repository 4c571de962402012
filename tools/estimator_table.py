#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Markdown table of an estimator ablation (tools/estimator_ablation.sh): one row per method, benchmark,
keypoint count and noise; one column per estimator run with official RR % (registered / all pairs), then
IR % (the mutual matches' inlier ratio, the same for every estimator), trusted pairs (wrong ones) and the
mean estimation seconds per pair of each run.
  tools/estimator_table.py OUT_DIR PREFIX [VARIANT...]   e.g. out/h11 mini m_ransac m_macc3 m_macc3cov
Run directories are OUT_DIR/PREFIX_VARIANT[_anything] (several per variant are merged)."""
import csv
import json
import sys
from pathlib import Path

out, prefix = Path(sys.argv[1]), sys.argv[2]
variants = sys.argv[3:] or ["m_ransac", "m_macc3"]


def rows_of(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    trust = {}
    with open(run_dir / "pairs.csv") as f:
        for p in csv.DictReader(f):
            if p["evaluated"] != "1":
                continue
            t = trust.setdefault((p["method"], p["benchmark"], int(p["keypoints"]), p["noise"]), [0, 0])
            if p["trusted"] == "1":
                t[0] += 1
                t[1] += p["registered"] != "1"
    rows = {}
    for r in summary["runs"]:
        pooled = r["pooled"]
        key = (r["method"], r["benchmark"], r["keypoints"], str(r["noise_type"]))
        rows[key] = {"rr": 100 * pooled["rr_official"], "registered": round(pooled["rr_all"] * pooled["evaluated"]),
                     "pairs": pooled["pairs"], "ir": 100 * pooled["inlier_ratio"], "trust": trust.get(key, [0, 0]),
                     "s": r["seconds_ransac_per_pair"]}
    return rows


runs = {}
for v in variants:
    for d in sorted(out.glob(f"{prefix}_{v}*")):
        rest = d.name[len(prefix) + 1:]
        if d.is_dir() and (d / "summary.json").exists() and (rest == v or rest.startswith(v + "_")):
            runs.setdefault(v, {}).update(rows_of(d))

keys = sorted({k for r in runs.values() for k in r}, key=lambda k: (k[0], k[3], k[1], -k[2]))
noise = {"0": "clean", "1": "noise 1", "2": "noise 2", "3": "noise 3", "4": "noise 4"}
print("| method | benchmark | kp | " + " | ".join(variants) + " | IR | trusted (wrong) | s/pair |")
print("|---|---|---|" + "---|" * len(variants) + "---|---|---|")
for k in keys:
    cells = [runs.get(v, {}).get(k) for v in variants]
    first = next(c for c in cells if c)
    rr = ["-" if c is None else f"{c['rr']:.1f} ({c['registered']}/{c['pairs']})" for c in cells]
    trusted = " / ".join("-" if c is None else f"{c['trust'][0]}" + (f" ({c['trust'][1]})" if c['trust'][1] else "")
                         for c in cells)
    secs = " / ".join("-" if c is None else f"{c['s']:.2f}" for c in cells)
    method = "SCNN" if k[0].startswith("scnn") else "FPFH"
    bench = k[1] + ("" if k[3] == "0" else " " + noise[k[3]])
    print(f"| {method} | {bench} | {k[2]} | " + " | ".join(rr) + f" | {first['ir']:.1f} | {trusted} | {secs} |")
