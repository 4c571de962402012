#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Prints the 3dmatch-mini tables of docs/results/real_pairs.md from the runs of tools/mini_benchmark.sh (summary.json and
pairs.csv of each run folder): FMR / IR / RR (scene mean, %) and registered/all pairs per method."""
import csv
import json
import os
import sys


def load(folder):
    with open(os.path.join(folder, "summary.json")) as f:
        summary = json.load(f)
    registered = {}
    with open(os.path.join(folder, "pairs.csv")) as f:
        for row in csv.DictReader(f):
            key = (row["method"], row["benchmark"], int(row["keypoints"]))
            done, total = registered.get(key, (0, 0))
            registered[key] = (done + int(row["registered"]), total + 1)
    return summary["runs"], registered


def cell(run, registered):
    m = run["scene_mean"]
    done, total = registered[(run["method"], run["benchmark"], run["keypoints"])]
    return "%.1f / %.1f / %.1f | %d/%d" % (100 * m["fmr"], 100 * m["inlier_ratio"], 100 * m["rr_official"], done, total)


def main(out):
    rows = [("kp", "3DMatch", "3DMatch"), ("kp", "3DLoMatch", "3DLoMatch"),
            ("noise1", "3DMatch", "3DMatch Noise 1 (N(0, 5 cm))"), ("noise2", "3DMatch", "3DMatch Noise 2 (U(+-5 cm))"),
            ("noise3", "3DMatch", "3DMatch Noise 3 (5% outliers)"),
            ("noise4", "3DMatch", "3DMatch Noise 4 (5 cm along the ray)"),
            ("rot", "3DMatch", "3DMatch rotated"), ("rot", "3DLoMatch", "3DLoMatch rotated")]
    print("| benchmark | SCNN (default model) | all | FPFH (5 cm) | all |\n|---|---|---|---|---|")
    for folder, bench, label in rows:
        runs, registered = load(os.path.join(out, folder))
        cells = [cell(r, registered) for method in ("scnn", "fpfh") for r in runs
                 if r["benchmark"] == bench and r["keypoints"] == 5000 and r["method"].startswith(method)]
        print("| %s | %s |" % (label, " | ".join(cells)))
    runs, _ = load(os.path.join(out, "kp"))
    kps = sorted({r["keypoints"] for r in runs}, reverse=True)
    print("\n| keypoints | " + " | ".join(str(k) for k in kps) + " |\n|---|" + "---|" * len(kps))
    for method, label in (("scnn", "SCNN"), ("fpfh", "FPFH")):
        cells = []
        for k in kps:
            rr = {r["benchmark"]: r["scene_mean"]["rr_official"] for r in runs
                  if r["keypoints"] == k and r["method"].startswith(method)}
            cells.append("%.0f / %.1f" % (100 * rr["3DMatch"], 100 * rr["3DLoMatch"]))
        print("| %s | %s |" % (label, " | ".join(cells)))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "out/readme"))
