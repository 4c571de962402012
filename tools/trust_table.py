#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Precision / recall of the trust verdict from tools/trust_calibration.sh runs (pairs.csv of each
positives_<threshold> and negatives_<threshold> folder). With --rule N,RATIO,SPREAD the verdict is
re-judged from the evidence columns (trust_inliers, num_correspondences, inlier_spread) for a candidate
rule, without re-running anything."""
import argparse
import csv
import glob
import os


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def verdict(row, rule):
    if rule is None:
        return row["trusted"] == "1"
    n, ratio, spread = rule
    corr = max(1, int(row["num_correspondences"]))
    return (row["converged"] == "1" and int(row["trust_inliers"]) >= n and int(row["trust_inliers"]) / corr >= ratio
            and float(row["inlier_spread"]) >= spread)


def table(out, rule):
    print("| RANSAC threshold | method | negatives trusted | positives trusted (wrong) | registered | "
          "recall of registered | precision |\n|---|---|---|---|---|---|---|")
    folders = [p for p in glob.glob(os.path.join(out, "positives_*")) if os.path.isdir(p)]
    for pos_dir in sorted(folders, key=lambda p: float(p.rsplit("_", 1)[1])):
        threshold = pos_dir.rsplit("_", 1)[1]
        neg_csv = os.path.join(out, "negatives_" + threshold, "pairs.csv")
        if not os.path.exists(neg_csv) or not os.path.exists(os.path.join(pos_dir, "pairs.csv")):
            continue  # a run still in progress
        pos = [r for r in rows(os.path.join(pos_dir, "pairs.csv")) if r["has_info"] == "1" and r["evaluated"] == "1"]
        neg = rows(neg_csv)
        for method in sorted({r["method"] for r in pos}, reverse=True):
            p = [r for r in pos if r["method"] == method]
            n = [r for r in neg if r["method"] == method]
            neg_trusted = sum(verdict(r, rule) for r in n)
            registered = [r for r in p if r["registered"] == "1"]
            trusted = [r for r in p if verdict(r, rule)]
            wrong = sum(r["registered"] != "1" for r in trusted)
            hits = sum(verdict(r, rule) for r in registered)
            all_trusted = len(trusted) + neg_trusted
            precision = 100.0 * (len(trusted) - wrong) / all_trusted if all_trusted else float("nan")
            recall = 100.0 * hits / len(registered) if registered else float("nan")
            print("| %s | %s | %d / %d | %d (%d) | %d / %d | %.1f%% | %.1f%% |" % (
                threshold, method.split(":")[0], neg_trusted, len(n), len(trusted), wrong, len(registered), len(p),
                recall, precision))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("out")
    ap.add_argument("--rule", help="N,RATIO,SPREAD: re-judge with this rule")
    a = ap.parse_args()
    rule = tuple(float(x) for x in a.rule.split(",")) if a.rule else None
    table(a.out, rule)


if __name__ == "__main__":
    main()
